"""A campaign row's metrics from the messages its run kept in memory (campaign.runner.run_one:
``run_headless(..., recorded=)`` + ``load_run(..., recorded=)``, no MCAP read) are those of the
run's bag (``tow-sil report``'s ``load_run`` + ``run_metrics`` and the verdict): the same Run,
series by series, the same metric and criterion values.  Short headless runs (~1 s CPU)."""
import math

import numpy as np
import pytest

from tow_sim.analysis.run import load_run
from tow_sim.campaign.runner import evaluate
from tow_sim.core.config import load_scenario
from tow_sim.headless import run_headless

CASE1 = "config/scenarios/case1_lateral_maneuver.yaml"
DROP = "id=d,target=sensors.tension,kind=dropout,start_s=0.3,end_s=0.6"
NOISE = "id=n,target=sensors.imu.gyro,kind=noise,sigma=0.01,start_s=0.2"


def _same(a, b):
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.shape == b.shape and a.dtype == b.dtype and (
            a.tobytes() == b.tobytes() if a.dtype != object else list(a) == list(b))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


@pytest.mark.parametrize("sets,faults", [(["sim.duration_s=2.5"], []),
                                         (["sim.duration_s=1.0"], [DROP, NOISE])],
                         ids=["case1", "faults"])
def test_metrics_from_memory_equal_metrics_from_the_bag(tmp_path, sets, faults):
    cfg = load_scenario(CASE1, sets, faults)
    mem: dict = {}
    run_headless(cfg, str(tmp_path), progress=False, scenario_path=CASE1, overrides=sets, recorded=mem)
    a, b = load_run(str(tmp_path)), load_run(str(tmp_path), recorded=mem["run"])
    assert mem["run"].kept and a.counts == b.counts
    for name in a.__dataclass_fields__:
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, dict) and not isinstance(x, type(None)) and name not in ("summary", "custom_data",
                                                                                  "counts", "schedule"):
            assert (x is None) == (y is None) and set(x) == set(y), name
            for k in x:
                assert _same(x[k], y[k]), (name, k)
        elif name == "cable_points":
            assert len(x) == len(y) and all(_same(p, q) for p, q in zip(x, y))
        else:
            assert _same(x, y), name
    ma, ca, va = evaluate(str(tmp_path), None, cfg, sets)
    mb, cb, vb = evaluate(str(tmp_path), None, cfg, sets, mem["run"])
    assert ma and set(ma) == set(mb) and all(_same(ma[k], mb[k]) for k in ma)
    assert ca == cb and (va is None) == (vb is None)
    if va is not None:
        assert [(r.id, r.passed, r.measured) for r in va.results] == [(r.id, r.passed, r.measured) for r in vb.results]
    if faults:
        assert "held_samples_tension" in b.status["values"][-1]     # the dropout reached the run


def test_a_run_too_long_to_keep_in_memory_is_read_from_its_bag(tmp_path, monkeypatch):
    from tow_sim.recording import Recorder
    monkeypatch.setattr(Recorder, "KEEP_MAX_BYTES", 200_000)       # ~0.5 s of Case 1
    sets = ["sim.duration_s=1.0"]
    cfg = load_scenario(CASE1, sets)
    mem: dict = {}
    run_headless(cfg, str(tmp_path), progress=False, scenario_path=CASE1, overrides=sets, recorded=mem)
    assert "run" not in mem                                       # evaluate() then reads the bag
    ma, _ca, _va = evaluate(str(tmp_path), None, cfg, sets, mem.get("run"))
    assert ma["duration_s"] == pytest.approx(1.0)

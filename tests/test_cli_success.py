"""Success paths of the analysis commands (tow-sil trim, trim-table, linearize, margins), run
in-process through tow_sim.cli.main, and the shipped trim tables regenerated and compared.

The failure paths are in test_config_errors.py.  Each check is physical or against the paper,
not a snapshot: the requested trim is what was asked, the linearisation is Eq. (18a) within the
README's -2.2 % (NOTES.md: from Table 1), the margins are Table 2/3's, the trim tables are
symmetric in Phi_T in uniform flow and equal what the solver gives today at sampled points.
"""
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from tow_sim.cli import main

ROOT = Path(__file__).resolve().parents[1]
TRIM = str(ROOT / "config" / "scenarios" / "towed_trim.yaml")
TABLES = ROOT / "config" / "trim_tables"


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_trim_json_is_the_requested_equilibrium(capsys):
    d = _json(capsys, ["trim", TRIM, "--json"])
    assert d["alpha_deg"] == pytest.approx(1.0) and d["beta_deg"] == pytest.approx(0.0)
    assert d["force_residual_N"] < 1e-6
    # straight and level, symmetric: no aileron, no rudder, the vehicle in the vertical plane
    assert d["commands_rad"]["aileron"] == 0.0 and d["commands_rad"]["rudder"] == 0.0
    assert abs(d["vehicle_position_rel_P_tug_axes_m"][1]) < 1e-9 and abs(d["phi_t_deg"]) < 1e-9
    # it trails behind and below P, the cable is in tension, heavier at the tug (cable weight
    # and drag add up along it)
    x, _y, z = d["vehicle_position_rel_P_tug_axes_m"]
    assert x < -40.0 and z > 0.0 and math.hypot(x, z) <= 50.0 + 1e-6
    assert 0.0 < d["tension_vehicle_N"] < d["tension_tug_N"]
    assert d["euler_deg"] == pytest.approx([0.0, 1.0, 0.0], abs=1e-9)       # level path: theta = alpha


def test_linearize_json_matches_eq18a(capsys):
    d = _json(capsys, ["linearize", TRIM, "--json"])
    q = d["q_de"]
    # Eq. (18a): 146.12 (s + 4.08)/(s^2 + 8.03 s + 291.29); the project's Table 1 reading gives
    # -2.2 % (README, NOTES.md)
    assert q["num"][0] == pytest.approx(146.12, rel=0.03)
    assert q["num"][1] / q["num"][0] == pytest.approx(4.08, rel=0.03)
    assert q["den"][1:] == pytest.approx([8.03, 291.29], rel=0.03)
    poles = [complex(*p) for p in q["poles"]]
    wn = abs(poles[0])
    assert wn == pytest.approx(17.07, rel=0.03) and -poles[0].real / wn == pytest.approx(0.235, rel=0.05)


def test_margins_json_against_tables_2_and_3(capsys):
    d = _json(capsys, ["margins", TRIM, "--json"])
    L = d["loops"]
    assert abs(L["roll"]["gm_db"] - 17.0) <= 2.0 and abs(L["roll"]["pm_deg"] - 70.0) <= 5.0
    for ax in ("pitch", "yaw"):
        assert abs(L[f"{ax}_inner"]["gm_db"] - 15.0) <= 3.0 and abs(L[f"{ax}_inner"]["pm_deg"] - 110.0) <= 10.0
        assert abs(L[f"{ax}_outer"]["gm_db"] - 25.0) <= 3.0 and abs(L[f"{ax}_outer"]["pm_deg"] - 60.0) <= 10.0


def test_trim_table_command_writes_a_symmetric_table(tmp_path, capsys):
    out = tmp_path / "t.json"
    assert main(["trim-table", TRIM, "--out", str(out), "--phi-t", "-15", "0", "15", "--theta-t", "45"]) == 0
    assert "3/3 trim points" in capsys.readouterr().out
    t = json.loads(out.read_text())
    assert t["phi_t_rad"] == pytest.approx([math.radians(v) for v in (-15, 0, 15)])
    assert t["theta_t_rad"] == pytest.approx([math.radians(45)]) and t["speeds_mps"] == [100.0]
    f = {k: np.array(v, dtype=float)[0, :, 0] for k, v in t["fields"].items()}
    # uniform flow, a symmetric vehicle and cable: mirror images in Phi_T
    for k in ("aileron_rad", "rudder_rad", "beta_rad"):
        assert f[k][0] == pytest.approx(-f[k][2], rel=1e-6, abs=1e-12) and abs(f[k][1]) < 1e-9, k
    for k in ("elevator_rad", "alpha_rad", "tension_tug_N", "tension_vehicle_N"):
        assert f[k][0] == pytest.approx(f[k][2], rel=1e-6), k
    assert f["rudder_rad"][2] != 0.0                       # off the vertical plane needs rudder
    # the same point through tow-sil trim --set trim.by=cable_angles
    d = _json(capsys, ["trim", TRIM, "--json", "--set", "trim.by=cable_angles", "--set", "trim.phi_t_deg=15",
                       "--set", "trim.theta_t_deg=45"])
    assert d["commands_rad"]["elevator"] == pytest.approx(f["elevator_rad"][2], rel=1e-6)
    assert d["commands_rad"]["rudder"] == pytest.approx(f["rudder_rad"][2], rel=1e-6)


def _sample(table, idx):
    return {k: v[idx[0]][idx[1]][idx[2]] for k, v in table["fields"].items()}


@pytest.mark.parametrize("name,points", [
    ("paper_vehicle_50m.json", [(0, 0, 0), (0, 6, 4), (0, 10, 8), (0, 2, 6)]),
    ("wake_20m.json", [(0, 1, 1), (0, 0, 2)]),
])
def test_shipped_trim_tables_are_what_the_solver_gives_today(name, points):
    """A few grid points of each shipped table, recomputed with the generator's own function on
    the table's recorded source and overrides: a table left stale by a physics change fails here
    (regenerate with the tow-sil trim-table command in its meta)."""
    from tow_sim.commands.trim_table import build_table
    t = json.loads((TABLES / name).read_text())
    meta = t["meta"]
    src = str(ROOT / meta["source"])
    assert os.path.exists(src), meta
    for i, j, k in points:
        new = build_table(src, meta["overrides"], [math.degrees(t["phi_t_rad"][j])],
                          [math.degrees(t["theta_t_rad"][k])], [t["speeds_mps"][i]], progress=False)
        want = _sample(t, (i, j, k))
        got = _sample(new, (0, 0, 0))
        for f, v in want.items():
            if v is None:
                assert got[f] is None, (name, (i, j, k), f)
            else:
                assert got[f] == pytest.approx(v, rel=1e-6, abs=1e-9), (name, (i, j, k), f, got[f], v)


def test_shipped_uniform_flow_table_is_symmetric_in_phi_t():
    t = json.loads((TABLES / "paper_vehicle_50m.json").read_text())
    phi = np.array(t["phi_t_rad"])
    assert np.allclose(phi, -phi[::-1])
    for k, sgn in (("rudder_rad", -1), ("aileron_rad", -1), ("elevator_rad", 1), ("tension_tug_N", 1)):
        a = np.array(t["fields"][k], dtype=float)[0]
        ok = np.isfinite(a) & np.isfinite(a[::-1])
        assert ok.sum() >= 0.5 * a.size, k
        assert np.allclose(a[ok], (sgn * a[::-1])[ok], rtol=1e-5, atol=1e-9), k


def test_demo_headless_writes_a_passing_run_and_its_report(tmp_path):
    """`tow-sil demo` (the README's main job; lockstep under `make demo`) composes `run` and
    `report`: its run options come from `run`'s own parser (a missing option once crashed it)."""
    out = tmp_path / "demo"
    assert main(["demo", "--mode", "headless", "--out", str(out)]) == 0
    run = out / "case1_lateral_maneuver"
    s = json.loads((run / "summary.json").read_text())
    assert s["ok"] and s["sim_time_s"] == pytest.approx(20.0) and s["verdict"]["status"] == "pass"
    assert (run / "run.mcap").stat().st_size > 0
    assert any(p.suffix == ".png" for p in out.rglob("*.png"))
    # a second demo into the same directory is refused without --overwrite
    assert main(["demo", "--mode", "headless", "--out", str(out)]) == 2

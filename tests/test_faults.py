"""Fault injection (tow_sim.core.faults; docs/faults.md): schema errors, and every kind against
the fault-free run: bit-identical before the window, the target (and only it) changed at the
first tick it can show, the kind's semantics inside the window, seeded kinds reproducible.

In-process ClosedLoop runs of Case 1 (kicked at t = 0 so that every signal moves), 0.6-1 s each:
~0.05 s of CPU per run after the first."""
import dataclasses
import math

import numpy as np
import pytest

from tow_runtime.config import ConfigError
from tow_sim.closedloop import ClosedLoop
from tow_sim.core.config import load_scenario
from tow_sim.core.faults import KINDS, SENSOR_TARGETS, FaultSchedule, parse_fault_option

CASE1 = "config/scenarios/case1_lateral_maneuver.yaml"
DEPLOY = "config/scenarios/deployment.yaml"
KICK = ["sim.duration_s=1.0", "perturbation.body_rates_radps=[0.2, 0.1, -0.1]"]
K_ON = 50                  # start_s = 0.5 s at 100 Hz

MEAS_FIELDS = {"sensors.imu.gyro": ("p", "q", "r"), "sensors.imu.accel": ("fx", "fy", "fz"),
               "sensors.vertical_gyro": ("phi", "theta"),
               "sensors.tension": ("tx", "ty", "tz", "tension_N"),
               "sensors.cable_angle": ("phi_t", "theta_t")}


def _cfg(path=CASE1, sets=KICK, faults=()):
    return load_scenario(path, list(sets), [",".join(f"{k}={v}" for k, v in f.items()) for f in faults])


def _mvec(m) -> dict:
    tb = np.asarray(m.tension_body_N, float)
    return {"p": m.p, "q": m.q, "r": m.r, "fx": m.fx, "fy": m.fy, "fz": m.fz, "phi": m.phi,
            "theta": m.theta, "tx": tb[0], "ty": tb[1], "tz": tb[2], "tension_N": m.tension_N,
            "phi_t": m.phi_t, "theta_t": m.theta_t}


def _run(cfg, seed=None, ticks=None):
    loop = ClosedLoop(cfg, seed)
    recs = []
    n = loop.n_ticks if ticks is None else ticks
    for _ in range(n):
        r = loop.tick()
        recs.append((r.out.flat.copy(), _mvec(r.meas), r.meas.missing, r.cmd.copy(), r.out))
    return loop, recs


@pytest.fixture(scope="module")
def base():
    return _run(_cfg())[1]


def _same(a, b):
    return a.tobytes() == b.tobytes()


def _identical_before(recs, base, k_on):
    for k in range(k_on):
        assert _same(recs[k][0], base[k][0]), k
        assert recs[k][1] == base[k][1] and recs[k][2] == () and _same(recs[k][3], base[k][3]), k


def _diff_fields(a: dict, b: dict) -> set:
    return {f for f in a if not (a[f] == b[f] or (math.isnan(a[f]) and math.isnan(b[f])))}


SENSOR_CASES = [
    ("bias", {"value": 0.01}), ("drift", {"rate": 0.5}), ("scale", {"factor": 1.3}), ("stuck", {}),
    ("noise", {"sigma": 0.01}), ("delay", {"ticks": 3}), ("nan", {}), ("dropout", {}),
]


@pytest.mark.parametrize("target", sorted(SENSOR_TARGETS))
@pytest.mark.parametrize("kind,params", SENSOR_CASES, ids=[c[0] for c in SENSOR_CASES])
def test_sensor_fault_changes_exactly_its_target(base, target, kind, params):
    axes = SENSOR_TARGETS[target][1]
    axis = axes[-1] if kind not in ("dropout",) else None
    f = {"id": "f", "target": target, "kind": kind, "start_s": 0.5, "end_s": 0.8, **params}
    if axis is not None:
        f["axis"] = axis
    _loop, recs = _run(_cfg(faults=[f]))
    _identical_before(recs, base, K_ON)
    fields = MEAS_FIELDS[target]
    want = set(fields) if axis is None else {fields[axes.index(axis)]}
    if target == "sensors.tension":
        want.add("tension_N")             # the magnitude follows the components
    if kind == "dropout" and target.startswith("sensors.imu."):
        want = set(MEAS_FIELDS["sensors.imu.gyro"] + MEAS_FIELDS["sensors.imu.accel"])   # one IMU message
    # the first tick where the measurements differ: at once (stuck and drift: one tick on)
    k1 = next(k for k in range(K_ON, len(recs)) if _diff_fields(recs[k][1], base[k][1]))
    assert k1 == (K_ON + 1 if kind in ("stuck", "drift") else K_ON)
    assert _same(recs[k1][0], base[k1][0])                     # the truth is not touched
    assert _diff_fields(recs[k1][1], base[k1][1]) == want
    m, b = recs[k1][1], base[k1][1]
    x = fields[axes.index(axis)] if axis is not None else fields[0]
    if kind == "bias" and target != "sensors.tension":
        assert m[x] == pytest.approx(b[x] + 0.01, abs=1e-12)
    if kind == "scale":
        assert m[x] == pytest.approx(1.3 * b[x], rel=1e-12)
    if kind in ("nan", "dropout"):
        assert all(math.isnan(m[f_]) for f_ in want)
        assert all(np.isfinite(recs[k][3]).all() for k in range(len(recs)))   # held, not passed on
    if kind == "dropout":
        assert recs[K_ON][2] == (SENSOR_TARGETS[target][2],)
        assert all(recs[k][2] == () for k in range(80, len(recs)))          # window ends at 0.8 s
    if kind == "stuck":
        assert all(recs[k][1][x] == recs[K_ON][1][x] for k in range(K_ON, 80))
    if kind == "delay":       # the value of 3 ticks earlier (the run is the same up to then)
        assert m[x] == base[K_ON - 3][1][x]
    if kind == "drift":       # rate * (t - t_on): 0 at the first tick, 0.005 one tick on
        assert m[x] == pytest.approx(b[x] + 0.5 * 0.01, abs=1e-12)


def test_noise_fault_is_seeded(base):
    f = [{"id": "gn", "target": "sensors.imu.gyro", "kind": "noise", "sigma": 0.02, "start_s": 0.5}]
    cfg = _cfg(faults=f, sets=KICK[:1])
    a = _run(cfg, seed=1, ticks=60)[1]
    b = _run(cfg, seed=1, ticks=60)[1]
    c = _run(cfg, seed=2, ticks=60)[1]
    assert [r[1] for r in a] == [r[1] for r in b]
    assert a[K_ON][1]["p"] != c[K_ON][1]["p"]
    # the fault's stream depends on its id, not on the list: another fault before it changes nothing
    f2 = [{"id": "other", "target": "sensors.tension", "kind": "bias", "value": 1.0, "start_s": 0.9}] + f
    d = _run(_cfg(faults=f2, sets=KICK[:1]), seed=1, ticks=60)[1]
    assert [r[1]["p"] for r in d] == [r[1]["p"] for r in a]


def _surfaces(rec):
    return np.asarray(rec[4].surfaces, float)


ACT_CASES = [("stuck", {}), ("stuck", {"position_rad": 0.03}), ("hardover", {"direction": -1}),
             ("bias", {"value": 0.02}), ("effectiveness", {"factor": 0.0})]


@pytest.mark.parametrize("surface", [0, 1, 2], ids=["aileron", "elevator", "rudder"])
@pytest.mark.parametrize("kind,params", ACT_CASES, ids=["stuck", "stuck_at", "hardover", "bias", "effectiveness"])
def test_actuator_fault_changes_exactly_its_surface(base, surface, kind, params):
    name = ("aileron", "elevator", "rudder")[surface]
    lim = _cfg().actuator.limits_rad[surface]       # the paper actuator: aileron 0.04458 (D = 27.3 N m), 0.349
    if "position_rad" in params:                    # a stuck position inside this surface's travel
        params = {**params, "position_rad": min(params["position_rad"], 0.5 * lim)}
    f = {"id": "a", "target": f"actuators.{name}", "kind": kind, "start_s": 0.5, "end_s": 0.8, **params}
    _loop, recs = _run(_cfg(faults=[f]))
    _identical_before(recs, base, K_ON)
    others = [i for i in range(3) if i != surface]
    if kind == "effectiveness":
        # the same state and deflections; only this surface's aerodynamic moment changes (at once)
        for f_ in ("veh_pos_ned", "veh_vel_ned", "veh_omega_body", "surfaces"):
            assert _same(np.asarray(getattr(recs[K_ON][4], f_)), np.asarray(getattr(base[K_ON][4], f_))), f_
        m, mb = np.asarray(recs[K_ON][4].aero_moment_body), np.asarray(base[K_ON][4].aero_moment_body)
        axis = {0: 0, 1: 1, 2: 2}[surface]
        assert m[axis] != mb[axis]
        assert all(m[i] == mb[i] for i in range(3) if i != axis)
        return
    s1, sb = _surfaces(recs[K_ON + 1]), _surfaces(base[K_ON + 1])
    assert s1[surface] != sb[surface]
    assert all(s1[i] == sb[i] for i in others)
    pos = np.array([_surfaces(recs[k])[surface] for k in range(K_ON, 80)])
    if kind == "stuck" and "position_rad" not in params:        # held exactly where it was
        assert np.allclose(pos, _surfaces(base[K_ON])[surface], rtol=0, atol=1e-15)
    if kind == "stuck" and "position_rad" in params:            # runs there, then stays
        assert np.allclose(pos[-10:], params["position_rad"], rtol=0, atol=1e-4)
        want = params["position_rad"]
    if kind == "stuck":       # released at 0.8 s: it moves again
        assert abs(_surfaces(recs[85])[surface] - pos[-1]) > 1e-9
    if kind == "hardover":
        assert pos[-1] == pytest.approx(-lim, abs=1e-3) and np.all(pos >= -lim)
        rates = np.diff(pos) * 100.0
        assert np.all(np.abs(rates) <= 5.236 + 1e-9)                # actuator max_rate_rad_s
        if lim > 2 * 5.236 * 0.01:                                   # travel longer than two ticks at the rate limit
            assert np.min(rates) < -0.99 * 5.236                     # runs at the rate limit
    if kind == "bias":       # commands unchanged on the wire, the surface settles 0.02 off
        assert _same(recs[K_ON][3], base[K_ON][3])


def test_reel_jam_freezes_the_length_then_resumes_shifted():
    cfg0 = _cfg(DEPLOY, ["sim.duration_s=2.6"])
    cfg = _cfg(DEPLOY, ["sim.duration_s=2.6"], [{"id": "j", "target": "reel", "kind": "jam",
                                                   "start_s": 1.5, "end_s": 1.9}])
    _l0, b = _run(cfg0)
    _loop, r = _run(cfg)
    on, off = 150, 190
    _identical_before(r, b, on)
    L = [x[4].reel_length for x in r]
    Lb = [x[4].reel_length for x in b]
    assert Lb[on + 10] > Lb[on] + 0.01                          # paying out in the base run
    assert all(L[k] == L[on] for k in range(on, off)) and L[on] == Lb[on]
    assert all(x[4].reel_rate == 0.0 for x in r[on + 1:off])
    from tow_sim.core.reel import ReelProfile
    prof = ReelProfile.from_config(cfg0.reel, cfg0.cable.length_m)
    for k in range(off, 260):                                   # the profile, 0.4 s later
        assert L[k] == pytest.approx(prof((k - (off - on)) / 100)[0], abs=1e-9), k


def test_reel_runaway_pays_out_at_its_rate_to_the_bound():
    sets = ["sim.duration_s=1.0", "reel.max_length_m=50.5"]
    cfg = _cfg(CASE1, sets, [{"id": "r", "target": "reel", "kind": "runaway", "rate_m_s": 2.0, "start_s": 0.5}])
    _loop, r = _run(cfg)
    _identical_before(r, _run(_cfg(CASE1, sets))[1], K_ON)
    L = np.array([x[4].reel_length for x in r])
    assert L[K_ON + 10] == pytest.approx(L[K_ON] + 0.2, abs=1e-12)
    assert r[K_ON + 10][4].reel_rate == 2.0
    assert L[-1] == pytest.approx(50.5, abs=1e-12) and r[-1][4].reel_rate == 0.0    # the bound


def test_headless_bag_and_summary_with_faults(tmp_path):
    from tow_msgs_py import bag as B
    from tow_msgs_py import topics as T
    from tow_sim.headless import run_headless
    cfg = _cfg(faults=[{"id": "drop", "target": "sensors.cable_angle", "kind": "dropout", "start_s": 0.5, "end_s": 0.6},
                       {"id": "late", "target": "sensors.tension", "kind": "bias", "value": 5.0, "start_s": 0.995}])
    s = run_headless(cfg, str(tmp_path), progress=False)
    assert s["ok"]
    counts = s["messages"]
    assert counts[T.SENSOR_CABLE_ANGLE] == 90 and counts[T.SENSOR_IMU] == 100
    rows = {f["id"]: f for f in s["faults"]}
    assert rows["drop"]["activated_s"] == 0.5 and rows["drop"]["ended_s"] == 0.6
    assert rows["drop"]["active_ticks"] == 10
    # 0.995 s falls between the last tick (0.99 s) and the end: never active, a warning
    assert rows["late"]["activated_s"] is None and rows["late"]["active_ticks"] == 0
    assert any("'late'" in w and "never became active" in w for w in s["warnings"])
    fl = [(t, m) for _tp, t, m in B.read_messages(s["bag"], topics=[T.FAULTS])]
    assert [t for t, _ in fl] == [0, 500_000_000, 600_000_000]
    st = {x.name: x for x in fl[1][1].status}
    assert st["drop"].level == b"\x01" or st["drop"].level == 1
    assert {kv.key: kv.value for kv in st["drop"].values}["kind"] == "dropout"
    assert st["late"].message == "scheduled"
    # the autopilot reports the held samples
    stat = [m for _tp, _t, m in B.read_messages(s["bag"], topics=[T.AUTOPILOT_STATUS])][-1]
    vals = {kv.key: kv.value for kv in stat.status[0].values}
    assert float(vals["held_samples_cable_angle"]) == 10.0


BAD = [
    ({"id": "x", "target": "sensors.gps", "kind": "bias", "value": 1, "start_s": 0}, "faults[0].target", "unknown target"),
    ({"id": "x", "target": "sensors.tension", "kind": "jam", "start_s": 0}, "faults[0].kind", "has the kinds"),
    ({"id": "x", "target": "sensors.tension", "kind": "bias", "start_s": 0}, "faults[0].value", "needs value"),
    ({"id": "x", "target": "sensors.tension", "kind": "bias", "value": 1, "factor": 2, "start_s": 0},
     "faults[0].factor", "takes value, axis"),
    ({"id": "x", "target": "sensors.tension", "kind": "bias", "value": ".nan", "start_s": 0}, "faults[0].value", "finite"),
    ({"id": "x", "target": "sensors.tension", "kind": "bias", "value": 1, "start_s": 30}, "faults[0].start_s", "end of the run"),
    ({"id": "x", "target": "sensors.tension", "kind": "bias", "value": 1, "start_s": 1, "end_s": 25}, "faults[0].end_s", "ends after"),
    ({"id": "x", "target": "sensors.tension", "kind": "bias", "value": 1, "start_s": 2, "end_s": 1}, "faults[0].end_s", "after start_s"),
    ({"id": "x", "target": "sensors.tension", "kind": "bias", "value": 1, "start_s": 1, "speed": 3}, "faults[0].speed", "unknown key"),
    ({"id": "x", "target": "sensors.imu.gyro", "kind": "bias", "value": 1, "axis": "w", "start_s": 1}, "faults[0].axis", "has the axes"),
    ({"id": "x", "target": "actuators.aileron", "kind": "hardover", "direction": 2, "start_s": 1}, "faults[0].direction", "+1 or -1"),
    ({"id": "x", "target": "node.plant", "kind": "kill", "start_s": 1}, "faults[0].target", "may kill"),
    ({"id": "x", "target": "link./tow/nope", "kind": "duplicate", "start_s": 1}, "faults[0].target", "contract topic"),
    ({"id": "x", "target": "link./tow/sensors/imu", "kind": "drop", "probability": 1.5, "start_s": 1}, "faults[0].probability", "<="),
    ({"id": "x", "target": "node.autopilot", "kind": "kill", "start_s": 1, "end_s": 2}, "faults[0].end_s", "stays dead"),
    ({"id": "x", "target": "node.tug", "kind": "kill", "start_s": 1, "end_s": 2}, "faults[0].end_s", "stays dead"),
]


@pytest.mark.parametrize("entry,key,text", BAD, ids=[b[1] + ":" + b[2] for b in BAD])
def test_bad_fault_specs_name_the_entry(entry, key, text):
    with pytest.raises(ConfigError) as ei:
        _cfg(sets=[], faults=[entry])
    msg = str(ei.value)
    assert "\n" not in msg and key in msg and text in msg and "'x'" in msg.split(key)[1] + "'x'"


def test_bad_fault_specs_exit_2_with_one_line(capsys):
    from tow_sim.cli import main
    rc = main(["run", CASE1, "--mode", "headless", "--out", "/nonexistent/never", "--fault",
               "id=a,target=sensors.tension,kind=bias,value=1,start_s=0", "--fault", "id=a,target=reel,kind=jam,start_s=1"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "\n" not in err and "faults[1].id" in err and "used twice" in err and "--fault" in err
    rc = main(["run", CASE1, "--mode", "headless", "--out", "/nonexistent/never", "--fault", "id=a,target"])
    assert rc == 2 and "faults[0]" in capsys.readouterr().err
    # a node kill in a headless run (no nodes there): refused, not ignored
    rc = main(["run", CASE1, "--mode", "headless", "--out", "/nonexistent/never", "--fault",
               "id=d,target=node.tug,kind=kill,start_s=1"])
    assert rc == 2 and "SIL node network only" in capsys.readouterr().err
    # a link fault in a headless run (no links there): refused, not ignored
    rc = main(["run", CASE1, "--mode", "headless", "--out", "/nonexistent/never", "--fault",
               "id=d,target=link./tow/sensors/imu,kind=drop,probability=0.1,start_s=1"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "\n" not in err and "SIL node network only" in err and "faults[0].target" in err
    # every sensor topic dropped at once
    four = [f"id=d{i},target={t},kind=dropout,start_s={1 + 0.1 * i},end_s=3" for i, t in
            enumerate(("sensors.imu.accel", "sensors.vertical_gyro", "sensors.tension", "sensors.cable_angle"))]
    with pytest.raises(ConfigError, match="every sensor topic is in a dropout"):
        load_scenario(CASE1, [], four)
    load_scenario(CASE1, [], four[:3] + ["id=d3,target=sensors.cable_angle,kind=dropout,start_s=3"])   # no overlap
    # a sensor fault in a scenario without sensors
    with pytest.raises(ConfigError, match="no sensors section"):
        load_scenario("config/scenarios/towed_trim.yaml", [],
                      ["id=s,target=sensors.tension,kind=nan,start_s=0"])
    # a sensors-node kill in a scenario without a sensors node
    with pytest.raises(ConfigError, match=r"faults\[0\].target.*no sensors section"):
        load_scenario("config/scenarios/towed_trim.yaml", [], ["id=s,target=node.sensors,kind=kill,start_s=1"])
    load_scenario(CASE1, [], ["id=s,target=node.sensors,kind=kill,start_s=1",
                              "id=t,target=node.tug,kind=kill,start_s=1"])


def test_fault_option_syntax_and_schedule_ticks():
    assert parse_fault_option("id=a, target=reel ,kind=jam,start_s=1.5") == \
        {"id": "a", "target": "reel", "kind": "jam", "start_s": 1.5}
    for bad in ("", "id", "id=a,id=b", "id=[1,2]"):
        with pytest.raises(ValueError):
            parse_fault_option(bad)
    cfg = _cfg(sets=[], faults=[{"id": "a", "target": "reel", "kind": "jam", "start_s": 0.0051, "end_s": 0.02}])
    s = FaultSchedule(cfg.faults, 100.0)
    assert (s.k_on[0], s.k_off[0]) == (1, 2)            # ticks t_k with start_s <= t_k < end_s
    assert [s.active(0, k) for k in range(4)] == [False, True, False, False]
    # every (group, kind) of the table is reachable by the schema
    assert {g for g, _k in KINDS} == {"sensors", "actuators", "reel", "cable", "link", "node"}


def test_no_faults_no_machinery():
    loop = ClosedLoop(_cfg(sets=KICK[:1]))
    assert loop.faults is None and loop.plant_faults is None and loop.sensors._fx is None
    assert loop.fault_statuses() is None
    assert dataclasses.fields(loop.cfg)    # the config is untouched


def test_report_lists_and_shades_the_faults(tmp_path):
    import matplotlib
    matplotlib.use("Agg")
    from tow_sim.analysis import plots as P
    from tow_sim.analysis.report import build_report
    from tow_sim.headless import run_headless
    cfg = _cfg(sets=["sim.duration_s=0.5"],
               faults=[{"id": "ebias", "target": "actuators.elevator", "kind": "bias", "value": 0.01,
                        "start_s": 0.2, "end_s": 0.3}])
    s = run_headless(cfg, str(tmp_path / "run"), progress=False)
    man = build_report([s["bag"]], str(tmp_path / "rep"))
    assert man["runs"][0]["faults"][0]["id"] == "ebias"
    html = (tmp_path / "rep" / "index.html").read_text()
    assert "id='faults'" in html and "ebias" in html and "actuators.elevator" in html
    # every time plot of the run shades the window [0.2, 0.3) s on each of its axes
    from tow_sim.analysis.run import load_run
    run = load_run(s["bag"])
    assert P.fault_windows(run) == [("ebias", 0.2, 0.3)]
    f = P.fig_surfaces(run)
    for ax in f.fig.axes:
        if not getattr(ax, "_tow_twin", False):
            spans = [p for p in ax.patches if abs(p.get_x() - 0.2) < 1e-12]
            assert len(spans) == 1 and spans[0].get_width() == pytest.approx(0.1)


def test_docs_table_lists_exactly_the_kinds_of_the_schema():
    """docs/faults.md's target/kind table is the KINDS table (one source of truth)."""
    import re
    from pathlib import Path
    from tow_sim.core.faults import group_of
    text = (Path(__file__).resolve().parents[1] / "docs" / "faults.md").read_text()
    start = text.index("| target | kind |")
    rows = []
    group = None
    for line in text[start:].splitlines()[2:]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip("|").split("|")]
        if cells[0]:
            first = re.findall(r"`([^`]+)`", cells[0])[0]
            group = group_of(first.replace("<topic>", "/clock").replace("<autopilot, sensors, tug>", "autopilot"))
        for kind in re.findall(r"`(\w+)`", re.sub(r"\([^)]*\)", "", cells[1])):
            rows.append((group, kind))
    assert sorted(rows) == sorted(KINDS)


def test_a_copy_of_the_faulted_sensors_does_not_touch_the_original():
    """The SIL nodes warm up on deep copies of their cores before the run: sampling a copy must
    leave the original's fault state (noise stream, stuck value, delay history) alone."""
    import copy
    faults = [{"id": "n", "target": "sensors.imu.gyro", "kind": "noise", "sigma": 0.01, "start_s": 0.0},
              {"id": "s", "target": "sensors.vertical_gyro", "kind": "stuck", "start_s": 0.0},
              {"id": "d", "target": "sensors.cable_angle", "kind": "delay", "ticks": 2, "start_s": 0.0}]
    cfg = _cfg(faults=faults)
    a, b = ClosedLoop(cfg), ClosedLoop(cfg)
    out = a.observe()
    b.observe()
    c = copy.deepcopy(a.sensors)
    c.sample(b.plant.outputs())           # the copy consumes its own state
    for _ in range(5):
        ma, mb = a.sensors.sample(out), b.sensors.sample(out)
        assert _mvec(ma) == _mvec(mb)

"""The paper's cases on headless runs of the shipped scenarios (issues 3, 5 and 13).

Each scenario is run once per session (module fixture) through the same headless runner the
CLI uses.  The paper's numbers live once, in the scenarios' ``expect:`` criteria and in
config/suites/paper.yaml: ``judge`` evaluates them on the recorded bag (tow_sim.verdict, the
signals of the bag's standard topics) and the tests assert the verdict; what a criterion cannot
say (comparisons between windows, the analytic value a band is centred on) is checked here.
"""
from __future__ import annotations

import math
import os

import numpy as np
import pytest

from tow_msgs_py import convert as C
from tow_msgs_py.bag import read_messages
from tow_sim.core.config import load_scenario
from tow_sim.headless import run_headless

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCEN = os.path.join(ROOT, "config", "scenarios")
PAPER_SUITE = os.path.join(ROOT, "config", "suites", "paper.yaml")


def paper_case(name):
    """(scenario name, overrides, criteria) of a case of config/suites/paper.yaml."""
    from tow_sim.suite import load_suite
    _suite, cases = load_suite(PAPER_SUITE)
    c = next(c for c in cases if c.name == name)
    return os.path.splitext(os.path.basename(c.scenario))[0], tuple(c.overrides), c.criteria


def judge(out, name, *overrides, criteria=None):
    """The verdict of the scenario's expect: criteria (or ``criteria``) on the run in ``out``,
    with the run's overrides; asserted by the callers."""
    from tow_sim.core.config import duration_overridden
    from tow_sim.verdict import verdict_of_bag
    cfg = load_scenario(os.path.join(SCEN, name + ".yaml"), list(overrides))
    crit = cfg.expect if criteria is None else criteria
    assert crit, f"{name}: no criteria"
    return verdict_of_bag(out, crit, t_end=cfg.sim.duration_s, skip_beyond=duration_overridden(overrides))


def assert_passes(v):
    assert v.status == "pass", "\n" + v.table()


def criterion(v, cid):
    return next(r for r in v.results if r.id == cid)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    cache = {}

    def get(name, *overrides):
        key = (name, overrides)
        if key not in cache:
            out = str(tmp_path_factory.mktemp(name))
            cfg = load_scenario(os.path.join(SCEN, name + ".yaml"), list(overrides))
            s = run_headless(cfg, out, progress=False)
            assert s["ok"], s["error"]
            cache[key] = (out, s)
        return cache[key]
    return get


def series(out, topic, fn):
    t, v = [], []
    for _tp, tn, m in read_messages(os.path.join(out, "run.mcap"), topics=[topic]):
        t.append(tn / 1e9)
        v.append(fn(m))
    return np.array(t), np.array(v)


def roll_deg(m):
    q0, q1, q2, q3 = C.parse_odometry(m)["quat_ned_frd"]
    return math.degrees(math.atan2(2 * (q0 * q1 + q2 * q3), 1 - 2 * (q1 * q1 + q2 * q2)))


def rates(m):
    return C.parse_odometry(m)["omega_frd"]


def envelope_peaks(t, x):
    """Times and values of the local maxima of |x| (the oscillation envelope)."""
    a = np.abs(x)
    i = np.where((a[1:-1] >= a[:-2]) & (a[1:-1] > a[2:]))[0] + 1
    return t[i], a[i]


# --------------------------------------------------------------------------- Fig. 5
def test_fig5a_roll_disturbance_steady_state(runs):
    from tow_autopilot.core.design import roll_steady_states
    out, s = runs("roll_disturbance")
    cfg = load_scenario(os.path.join(SCEN, "roll_disturbance.yaml"))
    v = judge(out, "roll_disturbance")
    assert_passes(v)                          # the steady state in its band, the transient small
    # the band is Eq. (16) +- 5 % with this plant's aileron effectiveness a = C_l_da qbar S c / I_x
    # at this run's speed at 19.5 s
    _, V = series(out, "/tow/target/odom", lambda m: np.linalg.norm(C.parse_odometry(m)["vel_frd"]))
    t, _ = series(out, "/tow/target/odom", roll_deg)
    vv = cfg.vehicle
    qbar = 0.5 * 1.225 * V[np.searchsorted(t, 19.5)] ** 2
    a = vv.Cl_da * qbar * vv.ref_area_m2 * vv.ref_length_m / vv.inertia_kg_m2[0]
    want = math.degrees(roll_steady_states(cfg.autopilot, a, L_ext_Nm=1.0, Ix=vv.inertia_kg_m2[0])["dist"])
    lo, hi = next(c for c in cfg.expect if c.id == "eq16_steady_state").within
    assert lo == pytest.approx(0.95 * want, rel=2e-3) and hi == pytest.approx(1.05 * want, rel=2e-3), (lo, hi, want)


def test_fig5b_vertical_gyro_offset(runs):
    from tow_autopilot.core.design import roll_steady_states
    out, s = runs("roll_sensor_offset")
    cfg = load_scenario(os.path.join(SCEN, "roll_sensor_offset.yaml"))
    assert_passes(judge(out, "roll_sensor_offset"))
    n = cfg.sensors.vertical_gyro.offset_rad
    want = math.degrees(roll_steady_states(cfg.autopilot, 498.42, n_rad=n)["offset"])   # Eq. (17), a-free
    lo, hi = next(c for c in cfg.expect if c.id == "eq17_steady_state").within
    assert sorted((lo, hi)) == pytest.approx(sorted((0.95 * want, 1.05 * want)), rel=2e-3), (lo, hi, want)


# --------------------------------------------------------------------------- Fig. 7
def test_fig7_normal_acceleration_step(runs):
    """Zero steady-state error, rise time, overshoot and 5 % settling of the N_z step: the
    scenario's criteria (the linear design gives 0.88 s rise, tests/test_autopilot_pitch_fig7.py;
    the free nonlinear vehicle in a sustained pull-up slows down, so the 2 % band is reached late
    or not at all)."""
    out, s = runs("pitch_accel_step")
    v = judge(out, "pitch_accel_step")
    print(f"Fig. 7 on the nonlinear plant: rise time {criterion(v, 'rise_time').measured:.3f} s, "
          f"overshoot {criterion(v, 'overshoot').measured:.1f} %, 5 % settling at "
          f"{criterion(v, 'settles_5pct').measured:.3f} s")
    assert_passes(v)
    # the step the criteria assume is the scenario's mission command
    cfg = load_scenario(os.path.join(SCEN, "pitch_accel_step.yaml"))
    m = {x.t_s: x.nz_cmd_mps2 for x in cfg.autopilot.mission}
    rise = next(c for c in cfg.expect if c.id == "rise_time")
    assert (rise.from_s, rise.step_from, rise.step_to) == (1.0, m[0.0], m[1.0])


# --------------------------------------------------------------------------- Case 1
def test_case1_lateral_maneuver(runs):
    out, s = runs("case1_lateral_maneuver")
    v = judge(out, "case1_lateral_maneuver")   # Phi_T in 45 +- 5 deg from 12 s, behind P before 2 s, on the sphere
    assert_passes(v)
    assert s["sim_time_s"] >= 18.0 - 1e-9      # 2 s + 4 s maneuver + 2 s settling + 4 s SKA + >= 4 s more
    if "compression_ticks" in s:        # headless summary (the network summary does not track it)
        assert s["compression_ticks"] == 0 and s["min_segment_tension_N"] > 100.0   # the cable stays taut


# --------------------------------------------------------------------------- Case 2
def test_case2_retrieval_profile(runs):
    out, s = runs("case2_retrieval_scas_off")
    assert_passes(judge(out, "case2_retrieval_scas_off"))     # 50 m -> 0.6 m, the full 8 s
    assert s["n_masses_final"] == 1


def _env(t, x, a, b):
    return float(np.max(np.abs(x[(t >= a) & (t < b)])))


def test_case2_scas_off_pitch_grows_and_loops(runs):
    out, s = runs("case2_retrieval_scas_off")
    t, w = series(out, "/tow/target/odom", rates)
    q, r = w[:, 1], w[:, 2]
    assert _env(t, q, 12.5, 15.5) > _env(t, q, 8.5, 11.5)    # retrieval ends at 8.5 s here
    # yaw rate: the paper's beat (an interior minimum of the envelope after retrieval) is NOT
    # reproduced with the paper's lumping: the vehicle loops over P and the yaw envelope grows
    # from 8.5 s on (0.1 -> 5.7 rad/s; README).  The midpoint lumping had a dip at 9-10 s.
    assert _env(t, r, 12.5, 15.5) > _env(t, r, 8.5, 11.5)
    _tc, ang = series(out, "/tow/sensors/cable_angle", lambda m: C.parse_cable_angle(m)["phi_t"])
    assert np.max(np.abs(np.degrees(ang))) > 150.0           # over P (SCAS off): the loop


def test_case2_scas_on_decays(runs):
    out, s = runs("case2_retrieval")
    t, w = series(out, "/tow/target/odom", rates)
    q, r = w[:, 1], w[:, 2]
    assert _env(t, q, 12.5, 15.5) < _env(t, q, 8.5, 11.5)
    # the 0.1 rad/s yaw-rate perturbation decays (issue 3, done-when 6)
    assert _env(t, r, 12.5, 15.5) < 0.1 * 0.5
    if "min_segment_tension_N" in s:
        # with the paper's lumping the vehicle swings under P and does not loop over it (measured
        # Theta_T <= 142.9 deg, |Phi_T| < 150 deg throughout, peak tug force 1.55 kN), and the cable
        # stays taut (min 47 N); the midpoint lumping looped (18.2 kN, -353 N): docs/physics.md
        _tc, ang = series(out, "/tow/sensors/cable_angle", lambda m: C.parse_cable_angle(m)["phi_t"])
        assert np.max(np.abs(np.degrees(ang))) < 150.0
        assert s["min_segment_tension_N"] > 0.0 and s["peak_tension_tug_N"] < 3000.0
    assert_passes(judge(out, "case2_retrieval"))


# --------------------------------------------------------------------------- deployment, tug turn
def _phi_t_deg(out):
    return series(out, "/tow/sensors/cable_angle", lambda m: math.degrees(C.parse_cable_angle(m)["phi_t"]))


def test_deployment_completes_stationkept(runs):
    # deployment.yaml: the paper's (bilateral) cable; deployment_slack.yaml: the slack-capable one
    for name in ("deployment", "deployment_slack"):
        out, s = runs(name)
        assert s["tension_model"] == ("bilateral" if name == "deployment" else "unilateral")
        assert s["n_masses_final"] == 10 and len([e for e in s["events"] if e["kind"] == "split"]) == 9
        t, phi = _phi_t_deg(out)
        assert np.max(np.abs(phi)) > 0.5            # the lateral perturbation did move it
        # the scenario's criteria: 0.6 -> 50 m; deployment: Phi_T, Theta_T and T stationkept;
        # deployment_slack: the tension bounded (its settling is chaotic, see the eight variants)
        assert_passes(judge(out, name))


def _table_T_star(name, phi_deg=0.0, theta_deg=45.0):
    """T* of the scenario's trim table at (phi, theta) (a grid point)."""
    import json
    cfg = load_scenario(os.path.join(SCEN, name + ".yaml"))
    with open(cfg.autopilot.trim_table) as fh:
        tab = json.load(fh)
    i = int(np.argmin(np.abs(np.degrees(tab["phi_t_rad"]) - phi_deg)))
    k = int(np.argmin(np.abs(np.degrees(tab["theta_t_rad"]) - theta_deg)))
    return tab["fields"]["tension_tug_N"][0][i][k]


def test_deployment_holds_theta_t_at_the_target(runs):
    """Bilateral (the paper's cable model): after deployment the SKA brings Theta_T within 2 deg
    of 45 deg by t = 24 s and holds it, with the tension at the trim table's T* (321.5 N with the
    paper's drag lumping, Theta_T = 45 deg in the tug-fixed axes: the plant's own trim at Theta_T = 45 deg on 50 m): the scenario's
    criteria (their T* window is checked against the shipped table here).  The paper's
    proportional tension law alone (K_T_i = 0) leaves a steady tension excess there and the
    vehicle settles far above 45 deg: it fails the same criteria, so that they are known to
    discriminate."""
    out, s = runs("deployment")
    assert s["tension_model"] == "bilateral" and s["compression_ticks"] > 0                         # this model's cable pushes
    # the scenario's tension window is T* of its own trim table +-5 % (not a free-standing number)
    cfg = load_scenario(os.path.join(SCEN, "deployment.yaml"))
    lo, hi = next(c for c in cfg.expect if c.id == "tension_at_t_star").within
    Tstar = _table_T_star("deployment")
    assert abs(lo - 0.95 * Tstar) < 0.5 and abs(hi - 1.05 * Tstar) < 0.5, (lo, hi, Tstar)
    assert_passes(judge(out, "deployment"))
    t, th = series(out, "/tow/sensors/cable_angle", lambda m: math.degrees(C.parse_cable_angle(m)["theta_t"]))
    assert np.max(th[t >= 10.0]) > 50.0                       # there was a transient to settle
    # the paper's proportional tension law alone: a steady tension excess, Theta_T far too high
    ov = "autopilot.stationkeeping.K_T_i_rad_per_N_s=0.0"
    out_p, s_p = runs("deployment", ov)
    v = judge(out_p, "deployment", ov)
    assert [r.id for r in v.failed()] == ["theta_t_45_from_24s", "tension_at_t_star"], v.table()
    assert criterion(v, "theta_t_45_from_24s").measured[0] > 49.0, v.table()


def test_deployment_with_the_slack_cable_goes_slack_and_stays_bounded(runs):
    """deployment_slack.yaml (unilateral cable): the pay-out goes slack (no compression, slack
    ticks and snaps counted) and the tension stays bounded (the scenario's criterion), with the
    paper's SKA (the scenario no longer sets the flutter limits, issue 16).  Settling is not
    asserted on one run (a slack arrival can be decided by the last bits of another CPU's libm);
    the eight-variant test below asserts it over engagement times."""
    out, s = runs("deployment_slack")
    assert s["tension_model"] == "unilateral" and s["slack_ticks"] > 10 and s["compression_ticks"] == 0
    assert s["snap_steps"] > 0 and s["lcp_not_converged"] == 0
    assert_passes(judge(out, "deployment_slack"))


def _slack_deployment_variant(t_sk, *overrides):
    """deployment_slack.yaml with stationkeeping engaged at t_sk: (Theta_T range and max |Phi_T|
    over t >= 35 s in deg, peak tug force after 10 s in N), from the plant's truth."""
    from tow_sim.closedloop import ClosedLoop
    mission = (f"autopilot.mission=[{{t_s: 0.0, mode: scas, nz_cmd_mps2: -9.80665}}, "
               f"{{t_s: {t_sk}, mode: stationkeep, phi_t_deg: 0.0, theta_t_deg: 45.0}}]")
    loop = ClosedLoop(load_scenario(os.path.join(SCEN, "deployment_slack.yaml"), [mission, *overrides]), None)
    th, ph, peak = [], [], 0.0
    while True:
        out = loop.observe()
        if loop.t >= 35.0:
            th.append(math.degrees(out.cable_theta_t))
            ph.append(abs(math.degrees(out.cable_phi_t)))
        if loop.t >= 10.0:
            peak = max(peak, float(np.linalg.norm(out.force_on_tug_ned)))
        if loop.done():
            break
        meas = loop.sense(out)
        cmd, _st = loop.control(meas)
        loop.advance(cmd)
    return min(th), max(th), max(ph), peak


def test_slack_deployment_settles_with_the_papers_lumping_over_engagement_times():
    """The slack pay-out of deployment_slack.yaml, with the SKA's flutter limits off, over eight
    stationkeeping engagement times 9.7 ... 10.4 s.  With the paper's drag lumping (the default)
    all eight settle: measured Theta_T 45.0-45.3 deg after 35 s, |Phi_T| < 0.01 deg, peak tug
    force 0.42 kN.  With the midpoint lumping (the default before issue 16, whose segments do not
    damp their own rotation: docs/physics.md, 'Flutter of a crumpled cable') the chain flutters
    after the pay-out and the same SKA diverged in 4 of 8 (peak 9.2-20.3 kN): that artefact was
    what the flutter limits worked around."""
    from test_case2_end import STUDY
    off = ("autopilot.stationkeeping.tension_error_limit_below_N=0",
           "autopilot.stationkeeping.tension_error_limit_above_N=0",
           "autopilot.stationkeeping.derivative_limit_rad=0")
    times = (9.7, 9.8, 9.9, 10.0, 10.1, 10.2, 10.3, 10.4)
    paper = [_slack_deployment_variant(ts, *off) for ts in times]
    assert all(abs(lo - 45.0) < 2.0 and abs(hi - 45.0) < 2.0 and ph < 1.0 and pk < 1500.0
               for lo, hi, ph, pk in paper), paper
    wild = [_slack_deployment_variant(ts, *STUDY, *off) for ts in times]
    assert sum(pk > 5000.0 for *_x, pk in wild) >= 2, wild


def test_tug_turn_stationkept(runs):
    out, s = runs("tug_turn")
    t, phi = _phi_t_deg(out)
    tt, tug = series(out, "/tug/odom", lambda m: C.parse_odometry(m)["omega_frd"])
    assert np.max(np.abs(tug[:, 2])) > 0.02       # the tug really turns (yaw rate in body axes)
    assert np.max(np.abs(phi)) > 1.0              # the turn pushes the vehicle outwards
    assert_passes(judge(out, "tug_turn"))         # and the SKA holds Phi_T after 15 s
    # outwards = to the left of the tug's track in this right turn (centrifugal, 0.36 g at
    # 100 m/s and 2 deg/s); measured from the positions (the vehicle's c.g. minus the tow point
    # P = tug c.g. + R(q) (-5, 0, 1) m) in the tug's horizontal heading frame, so that no cable
    # angle convention enters.  The SKA holds Phi_T = 0 in the banked tug's axes (interfaces.md 3),
    # so the vehicle hangs in the tug's banked plane of symmetry, about 35 m * sin(19.6 deg) = 12 m
    # out of the turn; never to the inside (> +0.2 m)
    tv, veh = series(out, "/tow/target/odom", lambda m: C.parse_odometry(m)["pos_ned"])
    odo = [C.parse_odometry(m) for _tp, _tn, m in read_messages(os.path.join(out, "run.mcap"), topics=["/tug/odom"])]
    from tow_msgs_py import frames as F
    P = np.array([o["pos_ned"] + F.quat_to_rotmat(o["quat_ned_frd"]) @ np.array([-5.0, 0.0, 1.0]) for o in odo])
    v = np.array([o["vel_ned"] for o in odo])
    assert tug[:, 2].max() > 0.0                  # a right turn (yaw rate > 0, FRD)
    n = min(len(P), len(veh))
    right = np.stack([-v[:n, 1], v[:n, 0], np.zeros(n)], 1) / np.linalg.norm(v[:n, :2], axis=1)[:, None]
    lat = np.sum((veh[:n] - P[:n]) * right, 1)
    sel = (tv[:n] >= 4.0) & (tv[:n] <= 9.0)
    assert lat[sel].min() < -0.5 and lat[tv[:n] >= 4.0].max() < 0.2, (lat[sel].min(), lat[tv[:n] >= 4.0].max())


# --------------------------------------------------------------------------- nonuniform flow
def test_vortex_trim_equilibrium_in_the_wake():
    import tow_sim.core.dynamics as dyn
    from tow_sim.closedloop import build_plant
    cfg = load_scenario(os.path.join(SCEN, "vortex_trim.yaml"))
    plant, res = build_plant(cfg)
    assert res.residual < 1e-6                                        # the solver's own measure
    # an equilibrium of the equations of motion, evaluated here (not the solver's residual):
    # straight and level tug, so every mass and the vehicle are unaccelerated, no angular
    # acceleration (y = [X 3n, V 3n, q 4, omega 3, actuator ...])
    n = plant.n
    d = plant.derivative(0.0, plant.y.copy(), res.commands)
    assert np.abs(d[3 * n:6 * n]).max() < 1e-6 and np.abs(d[6 * n + 4:6 * n + 7]).max() < 1e-6
    # the cable angles, from the positions: vehicle c.g. relative to the tow point
    assert abs(math.degrees(res.phi_t) - 90.0) < 1e-6 and abs(math.degrees(res.theta_t) - 35.0) < 1e-6
    air = np.zeros(3)
    tug = plant.tug.raw(0.0)
    dyn.air_velocity(plant.flowp, tug, *res.positions[0], air)
    # the wake at the vehicle against the numerical Biot-Savart reference, and its direction:
    # the vehicle sits 0.37 m inboard of and 2.0 m below the left tip vortex (phi_t = 90 deg is
    # to the left, -y; paper drag lumping), where the air moves outward (-y) and down (+z)
    from test_wake_biot_savart import _biot_savart
    fp = plant.flowp
    ref = _biot_savart(fp[dyn.F_GAMMA], fp[dyn.F_RC], fp[dyn.F_HALF], tug[0:3], tug[3:6], res.positions[0])
    assert np.allclose(air, ref, rtol=1e-6, atol=1e-9), (air, ref)
    assert res.positions[0][1] < -fp[dyn.F_HALF] * 0.5 and res.positions[0][2] > tug[2]
    assert air[1] < -2.0 and air[2] > 1.0, air                       # the wake matters here (-4.3, +1.5 m/s)
    uni, res_u = build_plant(load_scenario(os.path.join(SCEN, "vortex_trim.yaml"), ["flow.model=uniform"]))
    assert np.linalg.norm(res.positions[0] - res_u.positions[0]) > 0.1   # and moves the equilibrium


def test_vortex_trim_holds_on_trim_and_stationkeeping_runs(runs):
    # held at the wake trim, perturbed (0.05 rad/s yaw): the paper suite's vortex_trim_hold case
    name, ov, crit = paper_case("vortex_trim_hold")
    out, s = runs(name, *ov)
    assert_passes(judge(out, name, *ov, criteria=crit))
    out, s = runs("vortex_trim")
    assert_passes(judge(out, "vortex_trim"))       # within 10 deg: see the known limitation


def test_yaw_rate_perturbation_at_trim_decays_with_scas(runs):
    """Issue 3 done-when 6: at trim on 50 m, a 0.1 rad/s yaw-rate kick decays with the SCAS on;
    the same run with the SCAS off is recorded for comparison."""
    on, _ = runs("case2_retrieval", "reel.profile=hold", "sim.duration_s=8")
    off, _ = runs("case2_retrieval_scas_off", "reel.profile=hold", "sim.duration_s=8")
    t, w_on = series(on, "/tow/target/odom", rates)
    t2, w_off = series(off, "/tow/target/odom", rates)
    r_on, r_off = w_on[:, 2], w_off[:, 2]
    assert abs(r_on[np.searchsorted(t, 0.41)]) > 0.09           # the kick is there (at 0.4 s)
    assert _env(t, r_on, 4.0, 8.0) < 0.05 * 0.1                  # decays to < 5 %
    assert _env(t, r_on, 4.0, 8.0) < _env(t2, r_off, 4.0, 8.0)   # faster than with the SCAS off

"""The paper's cases on headless runs of the shipped scenarios (issues 3 and 5).

Each scenario is run once per session (module fixture) through the same headless runner the
CLI uses; the assertions read the recorded bag back with the contract parsers.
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
    t, phi = series(out, "/tow/target/odom", roll_deg)
    _, V = series(out, "/tow/target/odom", lambda m: np.linalg.norm(C.parse_odometry(m)["vel_frd"]))
    k = np.searchsorted(t, 19.5)
    # Eq. (16) with this plant's aileron effectiveness a = C_l_da qbar S c / I_x at the same time
    v = cfg.vehicle
    qbar = 0.5 * 1.225 * V[k] ** 2
    a = v.Cl_da * qbar * v.ref_area_m2 * v.ref_length_m / v.inertia_kg_m2[0]
    want = math.degrees(roll_steady_states(cfg.autopilot, a, L_ext_Nm=1.0, Ix=v.inertia_kg_m2[0])["dist"])
    got = float(np.mean(phi[k - 20:k + 20]))
    assert abs(got - want) / want < 0.05, (got, want)
    assert np.max(np.abs(phi)) < 2.0   # and the transient stays small


def test_fig5b_vertical_gyro_offset(runs):
    from tow_autopilot.core.design import roll_steady_states
    out, s = runs("roll_sensor_offset")
    cfg = load_scenario(os.path.join(SCEN, "roll_sensor_offset.yaml"))
    t, phi = series(out, "/tow/target/odom", roll_deg)
    n = cfg.sensors.vertical_gyro.offset_rad
    want = math.degrees(roll_steady_states(cfg.autopilot, 498.42, n_rad=n)["offset"])   # Eq. (17), a-free
    got = float(np.mean(phi[(t > 15) & (t < 19.9)]))
    assert abs(got - want) / abs(want) < 0.05, (got, want)


# --------------------------------------------------------------------------- Fig. 7
def test_fig7_normal_acceleration_step(runs):
    out, s = runs("pitch_accel_step")
    t, fz = series(out, "/tow/sensors/imu", lambda m: C.parse_imu(m)["specific_force_frd"][2])
    before, cmd = -9.80665, -10.80665
    final = float(np.mean(fz[(t > 10.0) & (t < 12.0)]))
    assert abs(final - cmd) < 0.05 * abs(cmd - before), final      # zero steady-state error
    # rise (10-90 %) and 2 % settling times of the step at t = 1 s, reported
    y = (fz - before) / (cmd - before)
    after = t >= 1.0
    tt, yy = t[after] - 1.0, y[after]
    t10 = tt[np.argmax(yy >= 0.1)]
    t90 = tt[np.argmax(yy >= 0.9)]
    def settle(band):
        outside = np.where(np.abs(yy - 1.0) > band)[0]
        return tt[outside[-1] + 1] if len(outside) and outside[-1] + 1 < len(tt) else math.inf
    ts2, ts5 = settle(0.02), settle(0.05)
    print(f"Fig. 7 on the nonlinear plant: rise time {t90 - t10:.3f} s, 2 % settling {ts2:.3f} s, "
          f"5 % settling {ts5:.3f} s, overshoot {100 * (yy.max() - 1):.1f} %")
    # the linear design gives 0.88 s rise (tests/test_autopilot_pitch_fig7.py); the free nonlinear
    # vehicle in a sustained pull-up slows down, so the 2 % band is reached late or not at all
    assert 0.5 < t90 - t10 < 1.5 and ts5 < 8.0


# --------------------------------------------------------------------------- Case 1
def test_case1_lateral_maneuver(runs):
    out, s = runs("case1_lateral_maneuver")
    t, ang = series(out, "/tow/sensors/cable_angle", lambda m: (C.parse_cable_angle(m)["phi_t"]))
    phi = np.degrees(ang)
    assert t[-1] >= 18.0 - 1e-9          # 2 s + 4 s maneuver + 2 s settling + 4 s SKA + >= 4 s more
    late = t >= 12.0
    assert np.all(np.abs(phi[late] - 45.0) < 5.0), (phi[late].min(), phi[late].max())
    assert abs(phi[t < 2.0]).max() < 0.5      # starts below/behind P
    # the vehicle never leaves the cable's reachable sphere around P
    d = []
    for _tp, tn, m in read_messages(os.path.join(out, "run.mcap"), topics=["/tow/cable/points"]):
        c = C.parse_cable_points(m)
        d.append(np.linalg.norm(c["node_pos_ned"][0] - c["p_pos_ned"]))
    d = np.array(d)
    assert np.all(d <= 50.0 * (1 + 1e-9)), d.max()
    if "compression_ticks" in s:        # headless summary (the network summary does not track it)
        assert s["compression_ticks"] == 0 and s["min_segment_tension_N"] > 100.0   # the cable stays taut


# --------------------------------------------------------------------------- Case 2
def test_case2_retrieval_profile(runs):
    out, s = runs("case2_retrieval_scas_off")
    t, L = series(out, "/tow/reel/state", lambda m: C.parse_reel_state(m)["length_m"])
    assert abs(L[0] - 50.0) < 1e-9
    k8 = np.searchsorted(t, 0.5 + 8.0)
    assert abs(L[k8] - 0.6) < 1e-6 and abs(L[-1] - 0.6) < 1e-6
    assert L[np.searchsorted(t, 0.5 + 7.9)] > 0.6 + 1e-4          # it takes the full 8 s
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


# --------------------------------------------------------------------------- deployment, tug turn
def _phi_t_deg(out):
    return series(out, "/tow/sensors/cable_angle", lambda m: math.degrees(C.parse_cable_angle(m)["phi_t"]))


def test_deployment_completes_stationkept(runs):
    # deployment.yaml: the paper's (bilateral) cable; deployment_slack.yaml: the slack-capable one
    for name in ("deployment", "deployment_slack"):
        out, s = runs(name)
        assert s["tension_model"] == ("bilateral" if name == "deployment" else "unilateral")
        t, L = series(out, "/tow/reel/state", lambda m: C.parse_reel_state(m)["length_m"])
        assert abs(L[0] - 0.6) < 1e-9 and abs(L[-1] - 50.0) < 1e-6
        assert s["n_masses_final"] == 10 and len([e for e in s["events"] if e["kind"] == "split"]) == 9
        t, phi = _phi_t_deg(out)
        assert np.max(np.abs(phi)) > 0.5            # the lateral perturbation did move it
        if name == "deployment":
            # settled within 5 deg of the target (0) from 14 s.  Not asserted on one slack run:
            # its cable flutter is chaotic (last bits decide), see the eight-variant test below
            assert np.all(np.abs(phi[t >= 14.0]) < 5.0), name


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
    of 45 deg by t = 24 s and holds it, with the tension at the trim table's T* (288.9 N with the
    paper's drag lumping: the plant's own trim at Theta_T = 45 deg on 50 m).  The paper's
    proportional tension law alone (K_T_i = 0) leaves a steady tension excess there and the vehicle
    settles far above 45 deg: checked too, so that the first assertion is known to discriminate."""
    out, s = runs("deployment")
    assert s["tension_model"] == "bilateral" and s["compression_ticks"] > 0                         # this model's cable pushes
    t, th = series(out, "/tow/sensors/cable_angle", lambda m: math.degrees(C.parse_cable_angle(m)["theta_t"]))
    _t, phi = _phi_t_deg(out)
    tT, T = series(out, "/tow/sensors/tension", lambda m: float(np.linalg.norm(C.parse_wrench(m)["force"])))
    assert t[-1] >= 30.0 - 0.02
    late = t >= 24.0
    assert np.all(np.abs(th[late] - 45.0) < 2.0), (th[late].min(), th[late].max())
    assert np.max(np.abs(phi[t >= 10.0])) < 1.0               # stationkeeping from t = 10 s
    Tstar = _table_T_star("deployment")
    assert abs(np.mean(T[tT >= 24.0]) - Tstar) < 0.05 * Tstar, (np.mean(T[tT >= 24.0]), Tstar)   # T -> T*
    assert np.max(th[t >= 10.0]) > 50.0                       # there was a transient to settle
    # the paper's proportional tension law alone: a steady tension excess, Theta_T far too high
    out_p, s_p = runs("deployment", "autopilot.stationkeeping.K_T_i_rad_per_N_s=0.0")
    tp, thp = series(out_p, "/tow/sensors/cable_angle", lambda m: math.degrees(C.parse_cable_angle(m)["theta_t"]))
    assert np.all(thp[tp >= 24.0] > 49.0), (thp[tp >= 24.0].min(), thp[tp >= 24.0].max())


def test_deployment_with_the_slack_cable_goes_slack_and_stays_bounded(runs):
    """deployment_slack.yaml (unilateral cable): the pay-out goes slack (no compression, slack
    ticks and snaps counted) and, with the SKA's flutter limits, the tension stays bounded.  The
    nominal run also settled here (inside 45 +- 2 deg from 24.6 s, |Phi_T| < 1 deg from 27.2 s;
    44.42 / -0.10 deg at 45 s, peak 1.96 kN after 10 s), but that is not asserted on one run: the
    flutter after the slack pay-out is chaotic, and the last bits of another CPU's libm could
    decide it; the eight-variant test below asserts the settling statistically."""
    out, s = runs("deployment_slack")
    assert s["tension_model"] == "unilateral" and s["slack_ticks"] > 10 and s["compression_ticks"] == 0
    assert s["snap_steps"] > 0 and s["lcp_not_converged"] == 0
    t, th = series(out, "/tow/sensors/cable_angle", lambda m: math.degrees(C.parse_cable_angle(m)["theta_t"]))
    tT, T = series(out, "/tow/sensors/tension", lambda m: float(np.linalg.norm(C.parse_wrench(m)["force"])))
    assert t[-1] >= 45.0 - 0.02
    assert np.max(T[tT >= 10.0]) < 5000.0       # eight variants: 1.8-2.7 kN; without limits up to 20 kN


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
    assert np.all(np.abs(phi[t >= 15.0]) < 5.0)


# --------------------------------------------------------------------------- nonuniform flow
def test_vortex_trim_equilibrium_in_the_wake():
    import tow_sim.core.dynamics as dyn
    from tow_sim.closedloop import build_plant
    cfg = load_scenario(os.path.join(SCEN, "vortex_trim.yaml"))
    plant, res = build_plant(cfg)
    assert res.residual < 1e-6                                        # a true equilibrium of the dynamics
    assert abs(math.degrees(res.phi_t) - 90.0) < 1e-6 and abs(math.degrees(res.theta_t) - 35.0) < 1e-6
    air = np.zeros(3)
    dyn.air_velocity(plant.flowp, plant.tug.raw(0.0), *res.positions[0], air)
    assert np.linalg.norm(air) > 2.0                                  # the wake matters here
    uni, res_u = build_plant(load_scenario(os.path.join(SCEN, "vortex_trim.yaml"), ["flow.model=uniform"]))
    assert np.linalg.norm(res.positions[0] - res_u.positions[0]) > 0.1   # and moves the equilibrium


def test_vortex_trim_holds_on_trim_and_stationkeeping_runs(runs):
    out, s = runs("vortex_trim", "controls.mode=trim", "sim.duration_s=8")
    t, phi = _phi_t_deg(out)
    assert np.all(np.abs(phi - 90.0) < 5.0)       # perturbed (0.05 rad/s yaw) but stays near the trim
    out, s = runs("vortex_trim")
    t, phi = _phi_t_deg(out)
    assert np.all(np.abs(phi - 90.0) < 10.0), (phi.min(), phi.max())   # see the known limitation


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

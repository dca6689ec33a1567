"""The unilateral (slack-capable) cable, ``cable.tension_model: unilateral`` (docs/physics.md,
'Slack cable'): tensions >= 0, a segment may be shorter than its length but never longer.

Each test shows the difference from the bilateral default where there is one."""
from __future__ import annotations

import itertools
import math
import os
import tempfile

import numpy as np
import pytest

from tow_runtime.config import ConfigError
from tow_sim.closedloop import ClosedLoop
from tow_sim.core import dynamics as dyn
from tow_sim.core.config import load_scenario
from tow_sim.core.plant import Plant, quat_to_matrix
from tow_sim.core.reference import reference_solve, reference_system
from tow_sim.headless import run_headless

from test_plant_physics import NO_AERO      # the no-aerodynamics overrides, shared

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCEN = os.path.join(ROOT, "config", "scenarios")
BASE = os.path.join(SCEN, "towed_trim.yaml")
G = 9.80665

# the tug pushes over into a 30 deg dive in 1 s: P accelerates downward at more than g for
# 0.1 s < t < 0.95 s (peak ~8 g)
DIVE = "tug.maneuvers=[{t_start_s: 0.0, kind: climb, transition_s: 1.0, climb_angle_deg: -30.0}]"


def plant_for(model, *overrides):
    return Plant(load_scenario(BASE, [*overrides, f"cable.tension_model={model}"]))


def hang_at(plant, t0):
    """The chain hanging straight down from P at rest relative to P, at plant time t0."""
    n = plant.n
    plant.step_index = int(round(t0 / plant.h))
    t0 = plant.step_index * plant.h
    ts = plant.tug.raw(t0)
    P, vP = ts[18:21], ts[21:24]
    r = plant.seglen.copy()
    r[n - 1] = plant.r_top(t0)
    X = P + np.cumsum(r[::-1])[::-1][:, None] * np.array([0.0, 0.0, 1.0])
    plant.set_state(X, np.tile(vP, (n, 1)), [1, 0, 0, 0], [0, 0, 0], t=t0)
    return X.copy(), vP.copy(), t0


# ------------------------------------------------------------------------- 1. free fall
def test_tow_point_diving_faster_than_g_chain_falls_freely():
    ov = [*NO_AERO, "cable.n_segments=5", "cable.length_m=20.0", "sim.plant_dt_s=0.001", DIVE]
    t0 = 0.2
    # bilateral (the paper's model): the chain is pushed down with P, every tension negative
    bi = plant_for("bilateral", *ov)
    hang_at(bi, t0)
    assert bi.tug.raw(bi.t)[26] > 2.0 * G
    _dy, Tb = bi.evaluate(bi.t, bi.y)
    assert np.all(Tb < -100.0), Tb
    # unilateral: every mass falls freely, no tension, for as long as P out-accelerates g
    pl = plant_for("unilateral", *ov)
    X0, V0, t0 = hang_at(pl, t0)
    n = pl.n
    dy, T = pl.evaluate(pl.t, pl.y)
    acc = dy[3 * n:6 * n].reshape(n, 3)
    assert np.all(T == 0.0)
    assert np.max(np.abs(acc - [0.0, 0.0, G])) <= 1e-9 * G, acc
    for k in range(3):                                  # to t = 0.5 s (P passes the top mass at ~0.6 s)
        pl.step(100)                                    # 0.1 s
        tau = pl.t - t0
        assert pl.tug.raw(pl.t)[26] > G
        np.testing.assert_array_equal(pl.tensions(), 0.0)
        dy, _T = pl.evaluate(pl.t, pl.y)
        assert np.max(np.abs(dy[3 * n:6 * n].reshape(n, 3) - [0.0, 0.0, G])) <= 1e-9 * G
        free = X0 + V0 * tau + 0.5 * np.array([0.0, 0.0, G]) * tau ** 2
        assert np.max(np.abs(pl.X - free)) <= 1e-9 * (1.0 + 0.5 * G * tau ** 2), (k, np.abs(pl.X - free).max())
        # and the top segment is slack: P has dived into the chain
        assert np.linalg.norm(pl.tug.raw(pl.t)[18:21] - pl.X[-1]) < pl.r_top() * (1 - 1e-3)


# ------------------------------------------------------------------------- 2. LCP reference
def _attachment(plant, y):
    """Attachment point of the cable on the vehicle and its velocity (rho in body axes)."""
    n = plant.n
    q = y[6 * n:6 * n + 4] / np.linalg.norm(y[6 * n:6 * n + 4])
    R = quat_to_matrix(q)
    rho = np.asarray(plant.cfg.vehicle.attach_point_body_m, float)
    return R, rho


def _taut_candidates(plant, y, t):
    """The classification of the model, written again: taut = |d| >= (1 - 1e-9) r and not
    separating (d.d' - r r' >= -1e-9 r (|v_lower| + |v_upper|))."""
    n = plant.n
    ts = plant.tug.raw(t)
    X = y[:3 * n].reshape(n, 3).copy()
    V = y[3 * n:6 * n].reshape(n, 3).copy()
    R, rho = _attachment(plant, y)
    X[0] = X[0] + R @ rho
    V[0] = V[0] + R @ np.cross(y[6 * n + 4:6 * n + 7], rho)
    pts = np.vstack([X, ts[18:21]])
    vel = np.vstack([V, ts[21:24]])
    r = plant.seglen.copy()
    r[n - 1] = plant.r_top(t)
    rd = np.zeros(n)
    rd[n - 1] = plant.reel(t)[1]
    d = np.diff(pts, axis=0)
    dd = np.diff(vel, axis=0)
    ln = np.linalg.norm(d, axis=1)
    c = (d * dd).sum(axis=1) - r * rd
    vs = np.linalg.norm(vel[:-1], axis=1) + np.linalg.norm(vel[1:], axis=1)
    return (ln >= r * (1 - 1e-9)) & (c >= -1e-9 * r * vs)


def _random_state(plant, rng, t, q, w):
    """Random chain hanging from P: some segments taut (|d| = r), some slack (0.5-0.95 r);
    random velocities, then the taut segments' length rate set to zero (most) or negative
    (separating, some).  Positions and velocities of the cable's ends (the attachment point
    for the vehicle), converted to the vehicle's c.g. at the end."""
    n = plant.n
    ts = plant.tug.raw(t)
    P, vP = ts[18:21], ts[21:24]
    r = plant.seglen.copy()
    r[n - 1] = plant.r_top(t)
    rd = np.zeros(n)
    rd[n - 1] = plant.reel(t)[1]
    slack = rng.random(n) < 0.35
    X = np.zeros((n, 3))
    V = vP + rng.normal(0.0, 4.0, (n, 3))
    up = P
    for s in range(n - 1, -1, -1):
        e = rng.normal(size=3) + [0.0, 0.0, 1.5]        # mostly hanging down
        e /= np.linalg.norm(e)
        X[s] = up + (rng.uniform(0.5, 0.95) if slack[s] else 1.0) * r[s] * e
        up = X[s]
    vu = vP
    for s in range(n - 1, -1, -1):
        d = (P if s == n - 1 else X[s + 1]) - X[s]
        vu = vP if s == n - 1 else V[s + 1]
        if not slack[s]:
            c = d @ (vu - V[s]) - r[s] * rd[s]
            target = 0.0 if rng.random() < 0.8 else -rng.uniform(0.05, 1.0) * np.linalg.norm(d)
            V[s] += (c - target) / (d @ d) * d           # now d.(vu - V_s) - r rd = target
    R = quat_to_matrix(q)
    rho = np.asarray(plant.cfg.vehicle.attach_point_body_m, float)
    X[0] -= R @ rho
    V[0] -= R @ np.cross(w, rho)
    return X, V


def _brute_force_lcp(plant, t, y, taut):
    """Every subset of the taut segments as the active set: the one with T >= 0 on it and no
    released taut segment lengthening (the LCP solution; unique, K being positive definite)."""
    sysm = reference_system(plant, t, y)
    n = plant.n
    cand = np.flatnonzero(taut)
    sols = []
    for k in range(len(cand) + 1):
        for sub in itertools.combinations(cand, k):
            a = np.zeros(n, bool)
            a[list(sub)] = True
            dy, T, resid = reference_solve(sysm, a)
            scale = 1.0 + np.abs(T).max()
            released = taut & ~a
            if np.all(T[a] >= -1e-11 * scale) and np.all(resid[released] <= 1e-9 * (1.0 + np.abs(resid).max())):
                sols.append((a, dy, T))
    return sols


def test_tensions_match_brute_force_lcp_on_random_states():
    rng = np.random.default_rng(20261213)
    seen = {"released": 0, "slack": 0, "tension": 0, "separating": 0}
    trials = 0
    for n in (2, 3, 4, 5, 6):
        for attach, flow, man in (("cg", "uniform", None), ("offset", "wake", DIVE)):
            ov = [f"cable.n_segments={n}", "cable.length_m=12.0", "reel.profile=ramp", "reel.rate_max_mps=-2.0",
                  "reel.ramp_s=1.0", "reel.ramp_down_start_s=1.5", "reel.end_s=2.5", "vehicle.aero_model=nonlinear"]
            if attach == "offset":
                ov.append("vehicle.attach_point_body_m=[0.3, 0.02, -0.05]")
            if flow == "wake":
                ov += ["flow.model=wake", "flow.wake_core_radius_m=0.8"]
            if man:
                ov.append(man)
            pl = plant_for("unilateral", *ov)
            for _trial in range(6):
                t = float(rng.uniform(0.1, 0.9))
                q = rng.normal(size=4)
                q /= np.linalg.norm(q)
                w = rng.normal(0, 1.0, 3)
                X, V = _random_state(pl, rng, t, q, w)
                pl.set_state(X, V, q, w, rng.normal(0, 0.05, 6), t=t)
                cmd = rng.normal(0, 0.05, 3)
                pl.set_command(cmd)
                dy, T = pl.evaluate(t, pl.y)
                taut = _taut_candidates(pl, pl.y, t)
                sols = _brute_force_lcp(pl, t, pl.y, taut)
                assert len(sols) == 1, (n, t, taut, [s[2] for s in sols])
                a, dy_ref, T_ref = sols[0]
                scale = 1.0 + np.abs(T_ref).max()
                assert np.max(np.abs(T - T_ref)) <= 1e-9 * scale, (T, T_ref)
                assert np.all(T >= 0.0)
                dscale = np.maximum(1.0, np.abs(dy_ref))
                assert np.max(np.abs(dy - dy_ref) / dscale) < 1e-8
                trials += 1
                seen["slack"] += int((~taut).any())
                seen["released"] += int((taut & ~a).any())
                seen["tension"] += int((T_ref > 0).any())
                seen["separating"] += int((~taut & (np.abs(pl.segment_length_errors()) < 1e-12)).any())
    # the random states exercise every branch: slack, separating, released by the LCP, in tension
    assert trials == 60 and min(seen.values()) >= 3, seen


# ------------------------------------------------------------------------- 3. energy
def test_thrown_chain_energy_never_increases_and_length_never_exceeded():
    h = 0.0005
    pl = plant_for("unilateral", *NO_AERO, "cable.n_segments=6", "cable.length_m=30.0", f"sim.plant_dt_s={h}")
    n = pl.n
    rng = np.random.default_rng(7)
    ts = pl.tug.raw(0.0)
    P, vP = ts[18:21], ts[21:24]
    pts = [P]
    for s, a in zip(range(n - 1, -1, -1), np.radians([-5.0, 0.0, 5.0, 10.0, 15.0, 20.0])):
        pts.append(pts[-1] + pl.seglen[s] * np.array([-math.sin(a), 0.0, math.cos(a)]))
    X = np.array(pts[1:][::-1])
    # thrown upward (4-10 m/s) with some sideways scatter: the chain goes slack, rises, falls
    # back and snaps taut
    V = vP + np.column_stack([rng.normal(0, 2, n), rng.normal(0, 2, n), -rng.uniform(4, 10, n)])
    pl.set_state(X, V, [1, 0, 0, 0], [0, 0, 0])
    pl._project()                     # the inelastic projection makes the thrown state admissible

    def energy():
        """Energy in P's frame (P moves at constant velocity): kinetic + potential."""
        m = pl.node_masses()
        ke = 0.5 * float((m * ((pl.V - vP) ** 2).sum(axis=1)).sum())
        return ke - float((m * (pl.X[:, 2] - pl.tug.raw(pl.t)[20])).sum()) * pl.g, ke

    E_prev, ke0 = energy()
    E0 = E_prev
    worst_rise = 0.0
    worst_len = 0.0
    slack_steps = 0
    for _k in range(int(round(6.0 / h))):
        pl.step(1)
        E, _ke = energy()
        worst_rise = max(worst_rise, E - E_prev)
        E_prev = E
        worst_len = max(worst_len, pl.segment_length_errors().max())
        slack_steps += int(np.any(pl.tensions() == 0.0))
    # slack-taut transitions happened and the snaps dissipated (measured: 10.9 J in one snap)
    assert slack_steps > 1000 and pl.lcp_stats[4] >= 1 and E0 - E_prev > 5.0, (slack_steps, pl.lcp_stats, E0 - E_prev)
    # no step gains energy beyond RK4's own truncation error while the chain is taut
    # (measured 7.0e-5 J at h = 0.5 ms, scaling ~h^5; KE0 = 522 J; the snaps dissipate 10.9 J)
    assert worst_rise < 1e-6 * ke0, (worst_rise, ke0)
    assert worst_len <= 1e-9, worst_len
    assert pl.lcp_stats[0] == 0 and pl.lcp_stats[2] == 0


# ------------------------------------------------------------------------- 4. scenarios
def _headless(name, *overrides):
    cfg = load_scenario(os.path.join(SCEN, name), list(overrides))
    with tempfile.TemporaryDirectory(prefix="tow_slack_") as d:
        return run_headless(cfg, d, progress=False)


def test_deployment_unilateral_never_compresses():
    bi = _headless("deployment.yaml", "cable.tension_model=bilateral")     # the scenario ships unilateral
    uni = _headless("deployment.yaml", "cable.tension_model=unilateral")
    assert bi["ok"] and uni["ok"]
    # bilateral: the model's cable pushes (measured -118 N, 137 ticks); unilateral: never
    assert bi["compression_ticks"] > 50 and bi["min_segment_tension_N"] < -50.0
    assert uni["tension_model"] == "unilateral"
    assert uni["min_segment_tension_N"] >= 0.0 and uni["compression_ticks"] == 0
    # ... the cable goes slack instead and snaps taut (measured 359 slack ticks, up to 4 of 10
    # segments slack, 19 snaps), the full 50 m are paid out, the complementarity solves converged
    assert uni["slack_ticks"] > 10 and uni["max_slack_segments"] >= 2 and uni["snap_steps"] > 0
    assert uni["n_masses_final"] == 10 and abs(uni["reel_length_final_m"] - 50.0) < 1e-9
    assert uni["lcp_not_converged"] == 0 and uni["max_projection_residual"] < 1e-12


def test_deployment_slack_phase_converges_with_the_step():
    """The slack/snap phase of the deployment is resolved: the vehicle relative to P at t = 10 s
    agrees for plant steps of 2 ms and 1 ms (measured 0.05 m apart; bilateral vs unilateral:
    2.5 m)."""
    rel = {}
    for dt in (0.002, 0.001):
        cfg = load_scenario(os.path.join(SCEN, "deployment.yaml"),
                            ["cable.tension_model=unilateral", f"sim.plant_dt_s={dt}", "sim.duration_s=10.0"])
        loop = ClosedLoop(cfg, None)
        while not loop.done():
            loop.tick()
        o = loop.plant.outputs()
        rel[dt] = o.veh_pos_ned - o.tug.p_pos_ned
        assert loop.plant.lcp_stats[4] > 0            # snaps happened
    assert np.linalg.norm(rel[0.002] - rel[0.001]) < 0.2, rel


def test_case1_unchanged_with_unilateral():
    """Case 1 stays taut (>= 170 N): the unilateral cable is the bilateral one, to the bit."""
    ys = {}
    for model in ("bilateral", "unilateral"):
        cfg = load_scenario(os.path.join(SCEN, "case1_lateral_maneuver.yaml"), [f"cable.tension_model={model}"])
        loop = ClosedLoop(cfg, None)
        while not loop.done():
            loop.tick()
        ys[model] = (loop.plant.y.copy(), loop.plant.outputs().tensions.copy(), loop.plant.lcp_stats.copy())
    (yb, Tb, _), (yu, Tu, su) = ys["bilateral"], ys["unilateral"]
    assert yb.shape == yu.shape
    assert np.max(np.abs(yb - yu)) <= 1e-9 * np.max(np.abs(yb))
    assert np.max(np.abs(Tb - Tu)) <= 1e-9 * np.max(np.abs(Tb)) and Tu.min() > 100.0
    assert su[3] == 0 and su[4] == 0                 # never slack, never snapped


# ------------------------------------------------------------------------- 5. config
@pytest.mark.parametrize("override,text", [
    ("cable.tension_model=elastic", "one of"),
    ("cable.tension_model=1", "one of"),
])
def test_bad_tension_model_names_the_key(override, text):
    with pytest.raises(ConfigError) as ei:
        load_scenario(BASE, [override])
    msg = str(ei.value)
    assert "\n" not in msg and "cable.tension_model" in msg and text in msg, msg


def test_unilateral_needs_the_projection():
    with pytest.raises(ConfigError) as ei:
        load_scenario(BASE, ["cable.tension_model=unilateral", "sim.project_constraints=false"])
    msg = str(ei.value)
    assert "\n" not in msg and "cable.tension_model" in msg and "project_constraints" in msg, msg


def test_default_is_bilateral():
    cfg = load_scenario(BASE)
    assert cfg.cable.tension_model == "bilateral"
    assert Plant(cfg).cablep[dyn.C_TENSION] == 0.0

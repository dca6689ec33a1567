#!/usr/bin/env python3
"""Print every figure of the README's "What it reproduces" table that comes from a headless run
of a shipped scenario (the transfer functions, margins and stability boundary have their own
commands: tow-sil linearize / margins / stability-boundary).

    python bench/paper_figures.py [--set KEY=VALUE ...] [--only NAME ...]

Each scenario runs once through the headless runner (as tests/test_paper_cases.py does); the
figures are read back from the bag.  Prints, asserts nothing.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tests"))

from tow_msgs_py import convert as C  # noqa: E402
from tow_sim.core.config import load_scenario  # noqa: E402
from tow_sim.headless import run_headless  # noqa: E402

from test_paper_cases import _env, envelope_peaks, rates, roll_deg, series  # noqa: E402

SCEN = os.path.join(ROOT, "config", "scenarios")


def run(name, ov, tmp):
    out = os.path.join(tmp, name)
    os.makedirs(out, exist_ok=True)
    cfg = load_scenario(os.path.join(SCEN, name + ".yaml"), list(ov))
    s = run_headless(cfg, out, progress=False)
    if not s["ok"]:
        raise SystemExit(f"{name}: {s['error']}")
    return out, s, cfg


def fig5(ov, tmp):
    from tow_autopilot.core.design import roll_steady_states
    out, s, cfg = run("roll_disturbance", ov, tmp)
    t, phi = series(out, "/tow/target/odom", roll_deg)
    k = np.searchsorted(t, 19.5)
    _, V = series(out, "/tow/target/odom", lambda m: np.linalg.norm(C.parse_odometry(m)["vel_frd"]))
    v = cfg.vehicle
    a = v.Cl_da * 0.5 * 1.225 * V[k] ** 2 * v.ref_area_m2 * v.ref_length_m / v.inertia_kg_m2[0]
    want = math.degrees(roll_steady_states(cfg.autopilot, a, L_ext_Nm=1.0, Ix=v.inertia_kg_m2[0])["dist"])
    got = float(np.mean(phi[k - 20:k + 20]))
    print(f"Fig. 5a (1 N m): phi_ss {got:.4f} deg, Eq. (16) with this plant's a {want:.4f} deg "
          f"({100 * (got - want) / want:+.1f} %), max |phi| {np.max(np.abs(phi)):.3f} deg")
    out, s, cfg = run("roll_sensor_offset", ov, tmp)
    t, phi = series(out, "/tow/target/odom", roll_deg)
    want = math.degrees(roll_steady_states(cfg.autopilot, 498.42, n_rad=cfg.sensors.vertical_gyro.offset_rad)["offset"])
    got = float(np.mean(phi[(t > 15) & (t < 19.9)]))
    print(f"Fig. 5b (1 deg gyro offset): phi_ss {got:.4f} deg, Eq. (17) {want:.4f} deg ({100 * (got - want) / abs(want):+.1f} %)")


def fig7(ov, tmp):
    out, s, cfg = run("pitch_accel_step", ov, tmp)
    t, fz = series(out, "/tow/sensors/imu", lambda m: C.parse_imu(m)["specific_force_frd"][2])
    before, cmd = -9.80665, -10.80665
    y = (fz - before) / (cmd - before)
    after = t >= 1.0
    tt, yy = t[after] - 1.0, y[after]
    t10, t90 = tt[np.argmax(yy >= 0.1)], tt[np.argmax(yy >= 0.9)]

    def settle(band):
        o = np.where(np.abs(yy - 1.0) > band)[0]
        return tt[o[-1] + 1] if len(o) and o[-1] + 1 < len(tt) else math.inf
    final = float(np.mean(fz[(t > 10.0) & (t < 12.0)]))
    print(f"Fig. 7 (N_z step, IMU specific force): rise 10-90 % {t90 - t10:.3f} s, overshoot {100 * (yy.max() - 1):.1f} %, "
          f"5 % settling {settle(0.05):.2f} s, 2 % settling {settle(0.02):.2f} s, error at 10-12 s {final - cmd:+.4f} m/s^2")


def case1(ov, tmp):
    out, s, cfg = run("case1_lateral_maneuver", ov, tmp)
    t, ang = series(out, "/tow/sensors/cable_angle", lambda m: (C.parse_cable_angle(m)["phi_t"], C.parse_cable_angle(m)["theta_t"]))
    phi, th = np.degrees(ang[:, 0]), np.degrees(ang[:, 1])
    late = t >= 12.0
    inside = np.abs(phi - 45.0) < 5.0
    # first time from which Phi_T stays within +-5 deg
    k = len(t) - np.argmax(~inside[::-1]) if not inside.all() else 0
    print(f"Case 1: Phi_T peak {phi.max():.1f} deg, after 12 s {phi[late].min():.2f}-{phi[late].max():.2f} deg, "
          f"within 45 +- 5 deg from t = {t[min(k, len(t) - 1)]:.2f} s; Theta_T after 12 s {th[late].min():.2f}-{th[late].max():.2f} deg; "
          f"min segment tension {s.get('min_segment_tension_N', float('nan')):.1f} N")


def case2(ov, tmp):
    for name in ("case2_retrieval_scas_off", "case2_retrieval"):
        out, s, cfg = run(name, ov, tmp)
        t, w = series(out, "/tow/target/odom", rates)
        q, r = w[:, 1], w[:, 2]
        tp, pk = envelope_peaks(t, r)
        e = pk[tp > 8.5]
        beat = any(e[i] < e[:i].max() * 0.7 and e[i] < e[i + 1:].max() * 0.7 for i in range(1, len(e) - 1))
        tc, ang = series(out, "/tow/sensors/cable_angle", lambda m: (C.parse_cable_angle(m)["phi_t"], C.parse_cable_angle(m)["theta_t"]))
        th = np.degrees(ang[:, 1])
        loops = int(np.sum(np.abs(np.degrees(ang[:, 0])) > 150.0))
        print(f"Case 2 {'SCAS off' if 'off' in name else 'SCAS on '}: q envelope 8.5-11.5 s {_env(t, q, 8.5, 11.5):.3f}, "
              f"12.5-15.5 s {_env(t, q, 12.5, 15.5):.3f} rad/s (x{_env(t, q, 12.5, 15.5) / _env(t, q, 8.5, 11.5):.2f}); "
              f"r envelope {_env(t, r, 8.5, 11.5):.3f} -> {_env(t, r, 12.5, 15.5):.3f} rad/s (x{_env(t, r, 12.5, 15.5) / _env(t, r, 8.5, 11.5):.2f}), "
              f"yaw beat (interior minimum) {'yes' if beat else 'no'}; Theta_T max {th.max():.1f} deg, "
              f"ticks with |Phi_T| > 150 deg (over P) {loops}; peak tug force {s.get('peak_tension_tug_N', float('nan')):.0f} N, "
              f"min segment tension {s.get('min_segment_tension_N', float('nan')):.1f} N")


def deployment(ov, tmp):
    out, s, cfg = run("deployment", ov, tmp)
    t, ang = series(out, "/tow/sensors/cable_angle", lambda m: (C.parse_cable_angle(m)["phi_t"], C.parse_cable_angle(m)["theta_t"]))
    phi, th = np.degrees(ang[:, 0]), np.degrees(ang[:, 1])
    inside = np.abs(th - 45.0) < 2.0
    k = len(t) - np.argmax(~inside[::-1]) if not inside.all() else 0
    print(f"deployment: Theta_T at the end {th[-1]:.2f} deg, within 45 +- 2 deg from t = {t[min(k, len(t) - 1)]:.2f} s, "
          f"max |Phi_T| after 10 s {np.max(np.abs(phi[t >= 10.0])):.3f} deg; peak tug force {s.get('peak_tension_tug_N', float('nan')):.0f} N")


PARTS = {"fig5": fig5, "fig7": fig7, "case1": case1, "case2": case2, "deployment": deployment}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--only", nargs="+", choices=list(PARTS), default=list(PARTS))
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for name in a.only:
            PARTS[name](a.set, tmp)
            sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())

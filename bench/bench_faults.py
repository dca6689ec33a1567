"""Fault injection: cost, and the figures of the shipped fault scenarios (docs/faults.md).

  cost       Case 1 headless (tow_sim.headless.run_headless, 20 s), real-time factor on CPU time
             with no fault and with 10 faults active from t = 0.5 s to the end; best of --repeat
  turbulence Case 1 without, in light and in moderate Dryden turbulence (seed 0)
  scenarios  each config/scenarios/faults_*.yaml headless (in-process ClosedLoop, truth every
             tick) against the same scenario without its faults, and the figures docs/faults.md
             quotes

    python bench/bench_faults.py [--repeat 3] [--only cost|scenarios]
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SC = os.path.join(ROOT, "config", "scenarios")
CASE1 = os.path.join(SC, "case1_lateral_maneuver.yaml")

TEN = [
    "id=f1,target=sensors.imu.gyro,kind=bias,axis=p,value=0.001,start_s=0.5",
    "id=f2,target=sensors.imu.accel,kind=noise,sigma=0.01,start_s=0.5",
    "id=f3,target=sensors.vertical_gyro,kind=drift,axis=theta,rate=1e-5,start_s=0.5",
    "id=f4,target=sensors.tension,kind=scale,factor=1.01,start_s=0.5",
    "id=f5,target=sensors.cable_angle,kind=delay,ticks=2,start_s=0.5",
    "id=f6,target=sensors.imu.gyro,kind=delay,axis=r,ticks=1,start_s=0.5",
    "id=f7,target=actuators.aileron,kind=bias,value=0.0005,start_s=0.5",
    "id=f8,target=actuators.rudder,kind=effectiveness,factor=0.95,start_s=0.5",
    "id=f9,target=actuators.elevator,kind=bias,value=-0.0005,start_s=0.5",
    "id=f10,target=reel,kind=jam,start_s=0.5",
]


def cost(repeat: int) -> None:
    from tow_sim.core.config import load_scenario
    from tow_sim.headless import run_headless
    res = {}
    for name, faults in (("no fault", []), ("10 faults", TEN), ("no fault", [])):
        cfg = load_scenario(CASE1, [], faults)
        best = 0.0
        for _ in range(repeat):
            with tempfile.TemporaryDirectory() as d:
                s = run_headless(cfg, d, progress=False)
            best = max(best, s["real_time_factor_cpu"])
        res.setdefault(name, []).append(best)
        print(f"  Case 1 headless 20 s, {name:9s}: real-time factor (CPU) {best:6.1f}  "
              f"(wall {s['real_time_factor']:.1f})", flush=True)
    base = max(res["no fault"])
    print(f"  10 active faults cost {100 * (1 - res['10 faults'][0] / base):+.1f} % of the no-fault RTF")


def _series(cfg, seed=None):
    from tow_sim.closedloop import ClosedLoop
    loop = ClosedLoop(cfg, seed)
    rows = []
    while True:
        out = loop.observe()
        rows.append((loop.t, *np.degrees(out.veh_euler[:2]), math.degrees(out.cable_phi_t),
                     math.degrees(out.cable_theta_t), float(np.linalg.norm(out.force_on_tug_ned)),
                     *np.degrees(out.surfaces), float(out.reel_length), float(np.min(out.tensions))))
        if loop.done():
            break
        meas = loop.sense(out)
        cmd, _ = loop.control(meas)
        loop.advance(cmd)
    a = np.array(rows)
    return {"t": a[:, 0], "phi": a[:, 1], "theta": a[:, 2], "phi_t": a[:, 3], "theta_t": a[:, 4],
            "T": a[:, 5], "da": a[:, 6], "de": a[:, 7], "dr": a[:, 8], "L": a[:, 9], "Tmin": a[:, 10]}


def _w(s, t0, t1=None):
    t = s["t"]
    return (t >= t0 - 1e-9) & (t <= (t[-1] if t1 is None else t1) + 1e-9)


def scenarios() -> None:
    import dataclasses

    from tow_sim.core.config import load_scenario

    def pair(name):
        cfg = load_scenario(os.path.join(SC, name + ".yaml"))
        return _series(cfg), _series(dataclasses.replace(cfg, faults=()))

    f, n = pair("faults_vertical_gyro_bias")
    w = _w(f, 15.0)
    print(f"  faults_vertical_gyro_bias: roll before 2 s {np.max(np.abs(f['phi'][f['t'] < 2])):.2e} deg; "
          f"mean roll 15-20 s {np.mean(f['phi'][w]):+.4f} deg (nominal {np.mean(n['phi'][w]):+.2e}; "
          f"Eq. 17: -0.1000); |roll| peak {np.max(np.abs(f['phi'])):.4f} deg")
    f, n = pair("faults_aileron_stuck")
    i3 = np.searchsorted(f["t"], 3.0)
    print(f"  faults_aileron_stuck (+0.5 deg from 3 s): aileron {f['da'][-1]:+.3f} deg at the end; roll range after 3 s "
          f"{f['phi'][i3:].min():.1f}..{f['phi'][i3:].max():.1f} deg (nominal {n['phi'][i3:].min():.2f}..{n['phi'][i3:].max():.2f}); "
          f"first |roll| > 90 deg at {f['t'][np.argmax(np.abs(f['phi']) > 90)]:.2f} s; Phi_T at 6/12/20 s "
          f"{f['phi_t'][600]:.1f}/{f['phi_t'][1200]:.1f}/{f['phi_t'][-1]:.1f} deg (nominal {n['phi_t'][600]:.1f}/"
          f"{n['phi_t'][1200]:.1f}/{n['phi_t'][-1]:.1f}); peak tension {f['T'].max():.0f} N (nominal {n['T'].max():.0f})")
    cfg = load_scenario(os.path.join(SC, "faults_aileron_stuck.yaml"))
    g = _series(dataclasses.replace(cfg, faults=(dataclasses.replace(cfg.faults[0], position_rad=None),)))
    print(f"    stuck where it is at 3 s instead: aileron {g['da'][-1]:+.4f} deg, max |roll - nominal| "
          f"{np.abs(g['phi'] - n['phi']).max():.2e} deg, final Phi_T {g['phi_t'][-1]:.2f} deg (nominal {n['phi_t'][-1]:.2f})")
    f, n = pair("faults_elevator_hardover")
    cfg = load_scenario(os.path.join(SC, "faults_elevator_hardover.yaml"))
    for end in (5.1, 5.2, 5.3, 5.5):
        f = f if end == 5.1 else _series(dataclasses.replace(cfg, faults=(dataclasses.replace(cfg.faults[0], end_s=end),)))
        w = _w(f, 5.0)
        tt = f["theta_t"]
        out_k = [k for k in range(len(tt)) if abs(tt[k] - 45.0) > 2.0]
        back = None if not out_k else ("never" if out_k[-1] == len(tt) - 1 else f"{f['t'][out_k[-1] + 1]:.2f}")
        print(f"  faults_elevator_hardover, {end - 5:.1f} s at +20 deg: Theta_T {tt[w].min():.1f}..{tt[w].max():.1f} deg "
              f"(nominal {n['theta_t'][w].min():.1f}..{n['theta_t'][w].max():.1f}); |Phi_T| max {np.abs(f['phi_t']).max():.1f} deg; "
              f"peak tension {f['T'][w].max():.0f} N (nominal {n['T'][w].max():.0f}); min segment tension {f['Tmin'].min():.0f} N; "
              f"back inside 45 +- 2 deg for good at {back} s; final Theta_T {tt[-1]:.2f} deg")
    f, n = pair("faults_tension_dropout")
    w = _w(f, 8.0)
    print(f"  faults_tension_dropout: max |dPhi_T| vs nominal 8-20 s {np.abs(f['phi_t'] - n['phi_t'])[w].max():.3f} deg, "
          f"max |dTheta_T| {np.abs(f['theta_t'] - n['theta_t'])[w].max():.3f} deg, max |d rudder| "
          f"{np.abs(f['dr'] - n['dr'])[w].max():.4f} deg, max |d elevator| {np.abs(f['de'] - n['de'])[w].max():.4f} deg; "
          f"final Phi_T {f['phi_t'][-1]:.3f} deg (nominal {n['phi_t'][-1]:.3f})")
    f, n = pair("faults_reel_jam")
    w = _w(f, 4.0, 6.0)
    print(f"  faults_reel_jam: L at 4/5/10/12 s {f['L'][400]:.2f}/{f['L'][500]:.2f}/{f['L'][1000]:.2f}/{f['L'][1200]:.2f} m "
          f"(nominal {n['L'][400]:.2f}/{n['L'][500]:.2f}/{n['L'][1000]:.2f}/{n['L'][1200]:.2f}); peak tension 4-6 s "
          f"{f['T'][w].max():.0f} N (nominal {n['T'][w].max():.0f}); min segment tension {f['Tmin'].min():.0f} N "
          f"(nominal {n['Tmin'].min():.0f}); Theta_T at 30 s {f['theta_t'][-1]:.2f} deg (nominal {n['theta_t'][-1]:.2f}); "
          f"|Theta_T - 45| max after 25 s {np.abs(f['theta_t'][_w(f, 25.0)] - 45).max():.2f} deg")
    cable_break()


def cable_break() -> None:
    """faults_cable_break: the vehicle's flight after the break (bilateral and unilateral cable)."""
    from tow_sim.closedloop import ClosedLoop
    from tow_sim.core.config import load_scenario
    from tow_sim.runstats import RunStats
    for sets in ([], ["cable.tension_model=unilateral"]):
        loop = ClosedLoop(load_scenario(os.path.join(SC, "faults_cable_break.yaml"), sets))
        rs = RunStats(loop.plant)
        rows, worst = [], 0.0
        while not loop.done():
            r = loop.tick()
            o = r.out
            rs.update(o)
            if r.t >= 4.0 - 1e-9:
                rows.append((r.t, -o.veh_pos_ned[2], o.airspeed, *np.degrees(o.veh_euler[:2]),
                             math.degrees(o.cable_phi_t), math.degrees(o.cable_theta_t),
                             float(np.linalg.norm(o.force_on_tug_ned)), o.tensions[0], *np.degrees(o.surfaces)))
                worst = max(worst, float(np.abs(loop.plant.segment_length_errors()).max()))
        a = np.array(rows)
        st = rs.summary("")
        at = {t: a[int(round((t - 4.0) * 100))] for t in (4.5, 6.0, 12.0)}
        print(f"  faults_cable_break {' '.join(sets) or '(bilateral)'}: tug force after 4 s max {a[:, 7].max():.1f} N; "
              f"altitude 4/12/20 s {a[0, 1]:.0f}/{at[12.0][1]:.0f}/{a[-1, 1]:.0f} m; airspeed min {a[:, 2].min():.1f} m/s; "
              f"pitch min {a[:, 4].min():.1f} deg, |roll| max {np.abs(a[:, 3]).max():.1f} deg; Theta_T at 4.5/6/20 s "
              f"{at[4.5][6]:.0f}/{at[6.0][6]:.0f}/{a[-1, 6]:.0f} deg, Phi_T at 6/20 s {at[6.0][5]:.0f}/{a[-1, 5]:.0f} deg; "
              f"tension at the vehicle {a[:, 8].min():.0f}..{a[:, 8].max():.0f} N; aileron/elevator/rudder "
              f"{a[:, 9].min():.2f}..{a[:, 9].max():.2f} / {a[:, 10].min():.1f}..{a[:, 10].max():.1f} / "
              f"{a[:, 11].min():.1f}..{a[:, 11].max():.1f} deg; min segment tension {st['min_segment_tension_N']:.1f} N, "
              f"compression ticks {st['compression_ticks']}, slack ticks {st['slack_ticks']}, snaps {st['snap_steps']}; "
              f"segment length error max {worst:.1e}")


def turbulence() -> None:
    from tow_sim.closedloop import ClosedLoop
    from tow_sim.core.config import load_scenario
    from tow_sim.core.turbulence import dryden_parameters
    for inten in (None, "light", "moderate"):
        sets = [] if inten is None else [f"disturbance.turbulence.intensity={inten}"]
        cfg = load_scenario(os.path.join(SC, "turbulence_moderate.yaml" if inten else "case1_lateral_maneuver.yaml"), sets)
        loop = ClosedLoop(cfg)
        rows = []
        while not loop.done():
            r = loop.tick()
            o = r.out
            rows.append((r.t, math.degrees(o.alpha), math.degrees(o.beta), math.degrees(o.cable_phi_t),
                         math.degrees(o.cable_theta_t), float(np.linalg.norm(o.force_on_tug_ned)), *o.air_vel_ned))
        a = np.array(rows)
        late = a[:, 0] >= 12.0
        par = "" if inten is None else " (sigma %.2f m/s, L %.0f m)" % tuple(x[0] for x in dryden_parameters(inten, 1000.0))
        print(f"  Case 1, {inten or 'no'} turbulence{par}: gust at the vehicle std (u, v, w) "
              f"{a[:, 6].std():.2f}, {a[:, 7].std():.2f}, {a[:, 8].std():.2f} m/s; alpha std {a[:, 1].std():.2f} deg, "
              f"range {a[:, 1].min():.1f}..{a[:, 1].max():.1f}; beta std {a[:, 2].std():.2f} deg; after 12 s Phi_T "
              f"{a[late, 3].min():.1f}..{a[late, 3].max():.1f}, Theta_T {a[late, 4].min():.1f}..{a[late, 4].max():.1f} deg; "
              f"peak tension {a[:, 5].max():.0f} N")


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--only", choices=["cost", "scenarios", "turbulence"])
    a = ap.parse_args()
    sys.path.insert(0, ROOT)
    t0 = time.perf_counter()
    if a.only in (None, "cost"):
        print("cost of the fault machinery")
        cost(a.repeat)
    if a.only in (None, "scenarios"):
        print("shipped fault scenarios (headless, faulted vs the same scenario without faults)")
        scenarios()
    if a.only in (None, "turbulence"):
        print("Dryden turbulence on Case 1 (turbulence_moderate.yaml; --set disturbance.turbulence.intensity=...)")
        turbulence()
    print(f"({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

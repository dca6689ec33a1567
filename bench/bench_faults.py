"""Fault injection: cost, and the figures of the shipped fault scenarios (docs/faults.md).

  cost       Case 1 headless (tow_sim.headless.run_headless, 20 s), real-time factor on CPU time
             with no fault against 10 faults active from t = 0.5 s to the end, and no fault
             against no fault with the fault machinery's hooks compiled out (compiled_out);
             --repeat interleaved pairs pinned to one CPU, the median of the paired ratios
  turbulence Case 1 without, in light and in moderate Dryden turbulence (seed 0)
  scenarios  each config/scenarios/faults_*.yaml headless (in-process ClosedLoop, truth every
             tick) against the same scenario without its faults, and the figures docs/faults.md
             quotes

  split      the same loop timed stage by stage and tick by tick: the per-tick minimum over
             --repeat interleaved runs (no fault, 10 faults, 10 faults with the sensor stage
             the identity): where the 10 faults' cost goes

    python bench/bench_faults.py [--repeat 3] [--only cost|split|scenarios|turbulence|reel_jam]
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


#: the fault machinery's hooks in the per-tick path of a run without faults: (module, object,
#: function, patterns of the lines that are there for faults only).  ``compiled_out()`` removes
#: them from the source (an ``if`` line with its block) and installs the result, which is what a
#: build without fault injection would run.
HOOKS = [
    ("tow_sim.closedloop", "ClosedLoop", "apply_schedule", [r"^\s*pf = self\.plant_faults$", r"^\s*if pf is not None"]),
    ("tow_sim.closedloop", "ClosedLoop", "advance", [r"^\s*if self\.faults is not None:"]),
    ("tow_sim.core.sensors", "Sensors", "sample", [r"^\s*fx = self\._fx$", r"^\s*if fx is not None:"]),
    ("tow_sim.headless", None, "run_headless", [r"^\s*fdue = loop\.faults_due", r"^\s*if fdue is not None and fdue\[k\]:"]),
]


def _strip(src: str, patterns) -> tuple[str, list[str]]:
    import re
    lines, out, cut = src.splitlines(), [], []
    i = 0
    while i < len(lines):
        ln = lines[i]
        if any(re.match(p, ln) for p in patterns):
            cut.append(ln.strip())
            ind = len(ln) - len(ln.lstrip())
            i += 1
            if ln.split("#")[0].rstrip().endswith(":"):     # and its block
                while i < len(lines) and (not lines[i].strip() or len(lines[i]) - len(lines[i].lstrip()) > ind):
                    i += 1
            continue
        out.append(ln)
        i += 1
    return "\n".join(out) + "\n", cut


class compiled_out:
    """Context: the hooks of HOOKS removed (and Autopilot._screen, the autopilot's screen of
    missing / non-finite samples, the identity)."""

    def __enter__(self):
        import importlib
        import inspect
        import textwrap
        self.saved, self.cut = [], []
        for mod_name, cls_name, fn_name, pats in HOOKS:
            mod = importlib.import_module(mod_name)
            owner = getattr(mod, cls_name) if cls_name else mod
            fn = owner.__dict__[fn_name]
            src, cut = _strip(textwrap.dedent(inspect.getsource(fn)), pats)
            if len(cut) != len(pats):
                raise RuntimeError(f"bench_faults.HOOKS out of date: {mod_name}.{fn_name} has {cut} of {pats}")
            ns: dict = {}
            exec(compile(src, f"<{fn_name} without fault hooks>", "exec"), mod.__dict__, ns)
            self.saved.append((owner, fn_name, fn))
            setattr(owner, fn_name, ns[fn_name])
            self.cut += [f"{fn_name}: {c}" for c in cut]
        from tow_autopilot.core.autopilot import Autopilot
        self.saved.append((Autopilot, "_screen", Autopilot.__dict__["_screen"]))
        Autopilot._screen = lambda self, meas: meas
        self.cut.append("Autopilot._screen: identity")
        return self

    def __exit__(self, *exc):
        for owner, name, fn in reversed(self.saved):
            setattr(owner, name, fn)
        return False


def _paired(label_a, label_b, run_a, run_b, repeat):
    """``repeat`` pairs of runs, the order alternated (ab, ba, ab, ...): the real-time factors
    of each, and the per-pair cost ratios rtf_a / rtf_b - 1 (= cpu_b / cpu_a - 1).  A pair's two
    runs see the same load, so the ratio is robust to the load changing between pairs, where a
    best-of over whole runs is not (one lucky run of either variant moves it by percents)."""
    ra, rb = [], []
    for r in range(repeat):
        if r % 2 == 0:
            ra.append(run_a()), rb.append(run_b())
        else:
            rb.append(run_b()), ra.append(run_a())
    for name, vals in ((label_a, ra), (label_b, rb)):
        print(f"  Case 1 headless 20 s, {name:38s}: real-time factor (CPU) best {max(vals):6.1f}, median "
              f"{np.median(vals):6.1f}  (runs: {' '.join(f'{v:.0f}' for v in vals)})", flush=True)
    pr = (np.array(ra) / np.array(rb) - 1) * 100
    # the median's 90 % interval by a seeded bootstrap over the pairs
    rng = np.random.default_rng(0)
    boot = np.median(pr[rng.integers(0, len(pr), (2000, len(pr)))], axis=1)
    lo, hi = np.percentile(boot, [5, 95])
    q1, q3 = np.percentile(pr, [25, 75])
    return ra, rb, pr, float(np.median(pr)), float(lo), float(hi), float(q1), float(q3)


def cost(repeat: int, compiled: bool = True) -> None:
    """Case 1 headless 20 s (run_headless, bag and summary written), CPU real-time factor:
    ``repeat`` interleaved pairs (no fault, 10 faults) pinned to one CPU; the cost is the median
    of the per-pair ratios (with its bootstrap 90 % interval); best-of figures for reference.
    Then the same for no fault against no fault with the fault machinery compiled out."""
    from tow_sim.core.config import load_scenario
    from tow_sim import headless
    try:
        os.sched_setaffinity(0, {max(os.sched_getaffinity(0))})
    except (AttributeError, OSError):
        pass
    cfgs = {"no fault": load_scenario(CASE1, [], []), "10 faults": load_scenario(CASE1, [], TEN)}

    def one(cfg, out=False):
        with (compiled_out() if out else _nullctx()) as co:
            with tempfile.TemporaryDirectory() as d:
                r = headless.run_headless(cfg, d, progress=False)["real_time_factor_cpu"]
            if out:
                one.cut = co.cut
            return r

    for c in cfgs.values():                     # warm (numba caches, imports)
        one(c)
    one(cfgs["no fault"], True)
    ra, rb, pr, med, lo, hi, q1, q3 = _paired("no fault", "10 faults", lambda: one(cfgs["no fault"]),
                                              lambda: one(cfgs["10 faults"]), repeat)
    print(f"  10 active faults cost (median of {repeat} paired ratios): {med:+.1f} %, 90 % interval of the median "
          f"{lo:+.1f} / {hi:+.1f} %, quartiles {q1:+.1f} / {q3:+.1f} %, {int(np.sum(pr < 5.0))} of {repeat} pairs "
          f"below +5 % (issue 12: < 5 %)")
    print(f"  best of {repeat} each: {100 * (max(ra) / max(rb) - 1):+.1f} %")
    if compiled:
        _a, _b, pr2, med2, lo2, hi2, _q1, _q3 = _paired(
            "no fault", "no fault, fault machinery compiled out", lambda: one(cfgs["no fault"]),
            lambda: one(cfgs["no fault"], True), repeat)
        print(f"  compiled out: {'; '.join(one.cut)}")
        print(f"  fault machinery with no fault scheduled: {-med2:+.1f} % CPU against compiled out (median of "
              f"{repeat} paired ratios, 90 % interval {-hi2:+.1f} / {-lo2:+.1f} %)")


def split(repeat: int) -> None:
    """Where the 10 faults' cost goes, per tick: the headless loop of Case 1 20 s (observe,
    sense, control, record, /tow/faults, advance: run_headless's calls) timed stage by stage at
    every tick, and each tick's time the minimum over ``repeat`` interleaved runs.  A
    preemption or a busy neighbour inflates single ticks, not the same tick in every run, so on a
    loaded machine the per-tick minimum is the cost of the code where best-of whole runs still
    varies by percents.  Variants: no fault, 10 faults, 10 faults with the sensor stage
    replaced by the identity (what the stage's arithmetic costs in the loop)."""
    from tow_msgs_py.bag import BagWriter
    from tow_msgs_py.convert import tick_ns
    from tow_sim.closedloop import ClosedLoop
    from tow_sim.core import faults as FM
    from tow_sim.core.config import load_scenario
    from tow_sim.recording import Recorder
    from tow_runtime.timing import Every
    try:
        os.sched_setaffinity(0, {max(os.sched_getaffinity(0))})
    except (AttributeError, OSError):
        pass
    clk = time.perf_counter_ns
    stages = ("observe", "sense", "control", "record", "faults", "advance")
    compile_real = FM.SensorFaults._compile

    def identity(_self, _active):
        from tow_runtime.types import Measurements

        def _stage(k, w, f, v, T, an, S, H):
            return w, f, v, T, an

        def _meas(k, t, w, f, v, T, an, S, H):        # Sensors.sample's own end, no fault
            return Measurements(t, w[0], w[1], w[2], f[0], f[1], f[2], v[0], v[1], np.array(T[:3]),
                                T[3], an[0], an[1], ())
        _stage.meas = _meas
        return _stage

    variants = [("no fault", [], False), ("10 faults", TEN, False),
                ("10 faults, sensor stage = identity", TEN, True)]
    cfgs = {name: load_scenario(CASE1, [], fl) for name, fl, _i in variants}

    def one(name, ident):
        FM.SensorFaults._compile = identity if ident else compile_real
        try:
            loop = ClosedLoop(cfgs[name], None)
            rate = loop.rate
            fdue = getattr(loop, "faults_due", None)
            old_tree = fdue is None and loop.faults is not None   # before the due map: the method
            rc = cfgs[name].record          # run_headless's recording rates
            ev_clock, ev_state, ev_cable = (Every(rc.clock_rate_hz, rate), Every(rc.state_rate_hz, rate),
                                            Every(rc.cable_rate_hz, rate))
            with tempfile.TemporaryDirectory() as d:
                rec = Recorder(BagWriter(os.path.join(d, "run.mcap"), custom_data={}))
                T = np.zeros((loop.n_ticks, len(stages)), np.int64)
                k = 0
                while True:
                    t_ns = tick_ns(k, rate)
                    t0 = clk()
                    out = loop.observe()
                    t1 = clk()
                    if loop.done():
                        break
                    meas = loop.sense(out)
                    t2 = clk()
                    cmd, _st = loop.control(meas)
                    t3 = clk()
                    rec.tick(out, meas, cmd, t_ns, clock=ev_clock(k), state=ev_state(k), cable=ev_cable(k))
                    t4 = clk()
                    if fdue is not None and fdue[k]:          # run_headless's test
                        rec.faults(loop.faults.statuses(k), t_ns)
                    elif old_tree:
                        fst = loop.fault_statuses()
                        if fst is not None:
                            rec.faults(fst, t_ns)
                    t5 = clk()
                    loop.advance(cmd)
                    T[k] = (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4, clk() - t5)
                    k += 1
                rec.close()
            return T
        finally:
            FM.SensorFaults._compile = compile_real

    for name, _fl, ident in variants:          # warm
        one(name, ident)
    best: dict = {}
    for r in range(repeat):
        for name, _fl, ident in (variants if r % 2 == 0 else variants[::-1]):
            T = one(name, ident)
            best[name] = T if name not in best else np.minimum(best[name], T)
    n = len(best["no fault"])
    print(f"  per tick, us (the minimum of each tick over {repeat} runs, summed / {n} ticks):")
    print(f"  {'':10s}" + "".join(f"{v[0]:>38s}" for v in variants))
    base = best["no fault"]
    for j, st in enumerate(stages + ("total",)):
        col = (lambda T: T[:, j].sum()) if st != "total" else (lambda T: T.sum())
        b = col(base) / n / 1e3
        row = f"  {st:10s}{b:38.2f}"
        for name, _fl, _i in variants[1:]:
            row += f"{col(best[name]) / n / 1e3 - b:+38.2f}"
        print(row)
    tot = base.sum()
    print(f"  10 faults: {100 * (best['10 faults'].sum() / tot - 1):+.1f} % of the per-tick cost "
          f"({tot / n / 1e3:.1f} us/tick; its sensor-stage arithmetic: "
          f"{(best['10 faults'].sum() - best[variants[2][0]].sum()) / n / 1e3:+.2f} us)")


class _nullctx:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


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


def reel_jam() -> None:
    """faults_reel_jam: the tension, where the vehicle is relative to P, and what the cable angles
    (the direction of the cable's last segment at the vehicle) do, against the fault-free run."""
    import dataclasses

    from tow_sim.analysis import geometry as G
    from tow_sim.closedloop import ClosedLoop
    from tow_sim.core.config import load_scenario

    def series(cfg):
        loop, rows = ClosedLoop(cfg), []
        while not loop.done():
            r = loop.tick()
            o = r.out
            rel = G.to_tug_axes((o.veh_pos_ned - o.tug.p_pos_ned).reshape(1, 3), o.tug.quat).reshape(-1)[:3]
            rows.append((r.t, *rel, float(np.linalg.norm(o.force_on_tug_ned)), math.degrees(o.cable_phi_t),
                         math.degrees(o.cable_theta_t), o.airspeed, *np.degrees(o.veh_euler[:2])))
        return np.array(rows)

    cfg = load_scenario(os.path.join(SC, "faults_reel_jam.yaml"))
    a, n = series(cfg), series(dataclasses.replace(cfg, faults=()))
    t = a[:, 0]
    w = t >= 4.0 - 1e-9
    big = w & (np.abs(a[:, 5]) > 90)
    wins, k0 = [], None
    for k in range(len(t)):
        if big[k] and k0 is None:
            k0 = k
        if k0 is not None and (not big[k] or k == len(t) - 1):
            wins.append(f"{t[k0]:.2f}-{t[k - 1 if not big[k] else k]:.2f}")
            k0 = None
    pk = int(np.argmax(np.where(w, a[:, 4], -1)))
    print(f"  faults_reel_jam: tension peak 4-6 s {a[(t >= 4) & (t <= 6), 4].max():.0f} N, overall {a[pk, 4]:.0f} N at "
          f"{t[pk]:.2f} s (fault-free {n[:, 4].max():.0f} N); tension < 20 N after 4 s: {int((w & (a[:, 4] < 20)).sum())} ticks")
    print(f"    |Phi_T| > 90 deg: {int(big.sum())} ticks in {wins}; unwrapped Phi_T after 4 s "
          f"{np.degrees(np.unwrap(np.radians(a[w, 5]))).min():.0f}..{np.degrees(np.unwrap(np.radians(a[w, 5]))).max():.0f} deg; "
          f"Theta_T 4-20 s {a[w & (t <= 20), 6].min():.1f}..{a[w & (t <= 20), 6].max():.1f} deg")
    ylim = t[w & (np.abs(a[:, 2]) > 0.5)]
    print(f"    vehicle rel. P in tug axes after 4 s: x_A {a[w, 1].min():.1f}..{a[w, 1].max():.1f} m, "
          f"z_A min {a[w, 3].min():.2f} m (> 0: below P), |y_A| > 0.5 m first at {ylim[0] if len(ylim) else None:.2f} s, "
          f"max {np.abs(a[w, 2]).max():.1f} m; roll {a[w, 8].min():.1f}..{a[w, 8].max():.1f}, pitch {a[w, 9].min():.1f}.."
          f"{a[w, 9].max():.1f} deg, airspeed min {a[w, 7].min():.1f} m/s; Phi_T at 12/15 s {a[1200, 5]:.1f}/{a[1500, 5]:.1f} deg")
    up = w & (a[:, 3] < 0)
    if up.any():
        print(f"    above P (z_A < 0): {int(up.sum())} ticks within {t[up][0]:.2f}-{t[up][-1]:.2f} s, "
              f"|y_A| there <= {np.abs(a[up, 2]).max():.2f} m, x_A {a[up, 1].min():.1f}..{a[up, 1].max():.1f} m; "
              f"before 10 s z_A >= {a[w & (t < 10), 3].min():.2f} m")
    dphi = np.abs((a[:, 5] - n[:, 5] + 180) % 360 - 180)
    for lim in (5.0, 2.0):
        off = np.where(w & ((np.abs(a[:, 6] - 45) > lim) | (dphi > lim)))[0]
        print(f"    Phi_T within {lim:g} deg of the fault-free run and Theta_T within {lim:g} deg of 45 for good from "
              f"{t[off[-1] + 1]:.2f} s")
    late = t >= 25 - 1e-9
    print(f"    Phi_T 25-30 s {a[late, 5].min():.2f}..{a[late, 5].max():.2f} deg; Theta_T at 30 s {a[-1, 6]:.2f} deg "
          f"(fault-free {n[-1, 6]:.2f})")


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
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-compiled-out", action="store_true",
                    help="leave out the compiled-out variant (e.g. on an older tree, whose hooks differ)")
    ap.add_argument("--only", choices=["cost", "split", "scenarios", "turbulence", "reel_jam"])
    a = ap.parse_args()
    sys.path.insert(0, ROOT)
    t0 = time.perf_counter()
    if a.only in (None, "cost"):
        print("cost of the fault machinery")
        cost(a.repeat, not a.no_compiled_out)
    if a.only in (None, "split"):
        print("where the cost of 10 faults goes (per-tick minimum over interleaved runs)")
        split(max(a.repeat, 5))
    if a.only in (None, "scenarios"):
        print("shipped fault scenarios (headless, faulted vs the same scenario without faults)")
        scenarios()
    if a.only in (None, "reel_jam"):
        print("the reel jam in detail (faults_reel_jam.yaml)")
        reel_jam()
    if a.only in (None, "turbulence"):
        print("Dryden turbulence on Case 1 (turbulence_moderate.yaml; --set disturbance.turbulence.intensity=...)")
        turbulence()
    print(f"({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Headless runner: the cores in the node network's order, recorded to DIR/run.mcap without DDS."""
from __future__ import annotations

import json
import os
import sys
import time

from tow_msgs_py.bag import BagWriter
from tow_msgs_py.convert import tick_ns
from tow_runtime.timing import Every

from .closedloop import ClosedLoop
from .recording import Recorder
from .runstats import RunStats
from .runsummary import command_summary, physics_summary


def run_headless(cfg, out_dir: str, seed: int | None = None, progress: bool = True,
                 scenario_path: str | None = None, overrides: list[str] | None = None,
                 wall_limit_s: float | None = None, recorded: dict | None = None) -> dict:
    """Run ``cfg`` to DIR/run.mcap + DIR/summary.json.  ``wall_limit_s``: stop the run (error
    'TimeoutError: ...', the bag kept readable) once it has taken that long on the wall clock.
    ``recorded``: a dict that gets ``recorded["run"]``, the analysed topics' messages as written
    to the bag, for ``analysis.run.load_run(DIR, recorded=...)`` (a campaign worker); not set
    when they outgrew ``Recorder.KEEP_MAX_BYTES`` (read the bag then)."""
    os.makedirs(out_dir, exist_ok=True)
    t_wall0 = time.perf_counter()
    deadline = t_wall0 + wall_limit_s if wall_limit_s is not None else None
    t_cpu0 = time.process_time()
    loop = ClosedLoop(cfg, seed)
    for w in loop.warnings:
        print(f"tow-sil: warning: {w}", file=sys.stderr)
    t_setup = time.perf_counter() - t_wall0
    cpu_setup = time.process_time() - t_cpu0
    rate = loop.rate
    rec = cfg.record
    every_state = Every(rec.state_rate_hz, rate)
    every_cable = Every(rec.cable_rate_hz, rate)
    every_clock = Every(rec.clock_rate_hz, rate)
    bag_path = os.path.join(out_dir, "run.mcap")
    tmp_path = bag_path + ".part"
    stats = RunStats(loop.plant)
    last_print = 0.0
    error = None
    custom = {"scenario": cfg.name, "mode": "headless", "seed": str(loop.seed)}
    writer = BagWriter(tmp_path, custom_data=custom)
    if recorded is not None:
        from .analysis.run import analysed_topics
        rec = Recorder(writer, keep=analysed_topics())
    else:
        rec = Recorder(writer)
    every_status = Every(10.0, rate)      # /tow/autopilot/status: 10 Hz (contract)
    fdue = loop.faults_due                # /tow/faults is due at tick k when fdue[k] (None: no faults)
    try:
        def record_truth(k, out, t_ns):
            rec.truth(out, t_ns, clock=every_clock(k), state=every_state(k), cable=every_cable(k))

        while True:
            k = loop.k
            t_ns = tick_ns(k, rate)
            out = loop.observe()
            stats.update(out)
            if loop.done():
                record_truth(k, out, t_ns)
                break
            try:
                meas = loop.sense(out)
                cmd, status = loop.control(meas)
            except BaseException:
                record_truth(k, out, t_ns)      # the truth of this tick is kept
                raise
            rec.tick(out, meas, cmd, t_ns, clock=every_clock(k), state=every_state(k),
                     cable=every_cable(k))
            if fdue is not None and fdue[k]:          # = loop.fault_statuses(), inlined
                rec.faults(loop.faults.statuses(k), t_ns)
            if status is not None and every_status(k):
                rec.status(status, t_ns)
            loop.advance(cmd)
            if deadline is not None and time.perf_counter() > deadline:
                raise TimeoutError(f"wall-clock limit of {wall_limit_s:g} s reached at t = {loop.t:.2f} s "
                                   f"of {cfg.sim.duration_s:g} s")
            if progress and sys.stderr.isatty():
                now = time.perf_counter()
                if now - last_print > 0.5:
                    last_print = now
                    print(f"\r{cfg.name}: t = {loop.t:7.2f} / {cfg.sim.duration_s:.2f} s", end="", file=sys.stderr)
    except Exception as exc:  # keep the bag readable and report
        error = f"{type(exc).__name__}: {exc}"
    finally:
        rec.close()          # buffered ticks, then the bag's summary and footer
        os.replace(tmp_path, bag_path)
    if progress and sys.stderr.isatty():
        print("", file=sys.stderr)
    wall = time.perf_counter() - t_wall0
    cpu = time.process_time() - t_cpu0
    try:
        o = loop.plant.outputs()
    except Exception as exc:  # a state that cannot even be evaluated: report, keep the bag
        error = error or f"{type(exc).__name__}: {exc}"
        o = out
    phys = physics_summary(loop, stats, cfg, o, t_setup)
    fault_rows, warnings = phys.pop("faults", []), phys.pop("fault_warnings", [])
    summary = {
        "scenario": cfg.name, "scenario_file": scenario_path, "overrides": list(overrides or []),
        "mode": "headless", "seed": loop.seed, "controls_mode": cfg.controls.mode,
        "ok": error is None, "error": error,
        **({"wall_limit_s": wall_limit_s} if wall_limit_s is not None else {}),
        "wall_time_s": wall,
        "real_time_factor": loop.t / max(wall - t_setup, 1e-9),
        # the same on this process's CPU time: what the code costs when other processes
        # share the cores (wall time then includes waiting for a core)
        "cpu_time_s": cpu, "real_time_factor_cpu": loop.t / max(cpu - cpu_setup, 1e-9),
        **phys,       # tow_sim.runsummary: the same keys as a network run's
        "messages": dict(rec.counts),
        **command_summary(None),   # no network in a headless run: all zero
        "faults": fault_rows, "warnings": list(loop.warnings) + list(warnings),
        "bag": bag_path,
    }
    with open(os.path.join(out_dir, "summary.json"), "w") as fh:
        json.dump(summary, fh, indent=2)
    if recorded is not None and rec.kept is not None:
        from types import SimpleNamespace
        recorded["run"] = SimpleNamespace(kept=rec.kept, counts=rec.counts,
                                          custom_data={str(k): str(v) for k, v in custom.items()})
    return summary

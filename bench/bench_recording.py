"""Recording cost per control tick: wire.py + BagWriter.write (rclpy) vs tow_sim.recording.Recorder.

Runs the Case 1 closed loop for a few hundred ticks to collect real inputs (PlantOutputs,
Measurements, command, autopilot status), then times only the recording of those ticks, the
way headless.py records them (clock, tug, plant state every tick; cable points every 5th tick;
4 sensors, surface command, status).  Prints CPU microseconds per tick (process time, best of --repeat).

    python bench/bench_recording.py [--ticks 300] [--repeat 3]
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

# CPU time of this process: the machine may be shared (other runs would inflate wall time)
_clock = time.process_time
HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def collect(n: int):
    from tow_sim.closedloop import ClosedLoop
    from tow_sim.core.config import load_scenario
    cfg = load_scenario(os.path.join(ROOT, "config", "scenarios", "case1_lateral_maneuver.yaml"))
    loop = ClosedLoop(cfg, 1)
    ticks = []
    for _ in range(n):
        k = loop.k
        t_ns = 10_000_000 * k
        out = loop.observe()
        meas = loop.sense(out)
        cmd, status = loop.control(meas)
        loop.advance(cmd)
        ticks.append((k, t_ns, out, meas, cmd, status))
    return ticks


def run_wire(ticks, path):
    from tow_msgs_py.bag import BagWriter
    from tow_sim import wire
    w = BagWriter(path, max_chunk_interval_s=1e9)
    t0 = _clock()
    for k, t_ns, out, meas, cmd, status in ticks:
        items = [wire.clock_message(t_ns)]
        items += wire.tug_messages(out.tug, t_ns)
        items += wire.plant_state_messages(out, t_ns)
        if k % 5 == 0:
            items.append(wire.cable_points_message(out, t_ns))
        items += wire.sensor_messages(meas, t_ns)
        items.append(wire.surface_cmd_message(cmd, t_ns))
        if status is not None:
            items.append(wire.status_message(status, t_ns))
        for topic, msg in items:
            w.write(topic, msg, t_ns)
    dt = _clock() - t0
    w.close()
    return dt


def run_recorder(ticks, path, compiled: bool = False):
    """Recorder per message group (fastcdr + write_raw_many), or with ``compiled`` its
    Recorder.tick path (tow_msgs_py.fastcdr_block, buffered); status in both."""
    from tow_msgs_py.bag import BagWriter
    from tow_sim.recording import Recorder
    w = BagWriter(path, max_chunk_interval_s=1e9)
    rec = Recorder(w)
    t0 = _clock()
    for k, t_ns, out, meas, cmd, status in ticks:
        if compiled:
            rec.tick(out, meas, cmd, t_ns, clock=True, state=True, cable=(k % 5 == 0))
        else:
            rec.truth(out, t_ns, clock=True, state=True, cable=(k % 5 == 0))
            rec.sensors(meas, t_ns)
            rec.surface_cmd(cmd, t_ns)
        if status is not None:
            rec.status(status, t_ns)
    rec.flush()
    dt = _clock() - t0
    w.close()
    return dt


def run_encode_only(ticks):
    """fastcdr encoding alone (no bag)."""
    from tow_msgs_py import fastcdr as X
    from tow_msgs_py import topics as TP
    t0 = _clock()
    for k, t_ns, out, meas, cmd, status in ticks:
        X.clock_cdr(t_ns)
        tug = out.tug
        X.odometry_cdr(t_ns, tug.pos_ned, tug.vel_ned, tug.quat, tug.omega_body, TP.MAP, TP.TUG_BASE)
        X.odometry_cdr(t_ns, out.veh_pos_ned, out.veh_vel_ned, out.veh_quat, out.veh_omega_body)
        X.accel_cdr(t_ns, out.veh_acc_ned, out.veh_omega_dot_body)
        X.wrench_cdr(t_ns, out.force_on_tug_ned)
        X.reel_state_cdr(t_ns, out.reel_length, out.reel_rate)
        X.surfaces_cdr(t_ns, out.surfaces)
        if k % 5 == 0:
            X.cable_points_cdr(t_ns, tug.p_pos_ned, out.node_pos_ned, out.veh_quat)
        X.imu_cdr(t_ns, (meas.p, meas.q, meas.r), (meas.fx, meas.fy, meas.fz))
        X.vertical_gyro_cdr(t_ns, meas.phi, meas.theta)
        X.wrench_cdr(t_ns, meas.tension_body_N, None, TP.TUG_BASE)
        X.cable_angle_cdr(t_ns, meas.phi_t, meas.theta_t)
        X.surface_cmd_cdr(t_ns, cmd)
        if status is not None:
            X.status_cdr(t_ns, status)
    return _clock() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=300)
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args(argv)
    ticks = collect(a.ticks)
    n = len(ticks)
    msgs = 13 + 1 / 5
    with tempfile.TemporaryDirectory() as d:
        best = {}
        for r in range(a.repeat):
            for name, fn in (("wire.py + BagWriter.write", lambda: run_wire(ticks, os.path.join(d, "w.mcap"))),
                             ("Recorder (fastcdr + write_raw_many)", lambda: run_recorder(ticks, os.path.join(d, "r.mcap"))),
                             ("Recorder.tick (fastcdr_block)", lambda: run_recorder(ticks, os.path.join(d, "t.mcap"), compiled=True)),
                             ("fastcdr encoding only", lambda: run_encode_only(ticks))):
                dt = fn()
                best[name] = min(best.get(name, float("inf")), dt)
        print(f"{n} ticks of case1_lateral_maneuver (~{msgs:.1f} messages/tick), best of {a.repeat}:")
        base = best["wire.py + BagWriter.write"]
        for name, dt in best.items():
            print(f"  {name:38s} {dt / n * 1e6:9.1f} us/tick   ({base / dt:6.1f}x)")
        print(f"  bag sizes: wire {os.path.getsize(os.path.join(d, 'w.mcap'))} B, "
              f"recorder {os.path.getsize(os.path.join(d, 'r.mcap'))} B")
    return 0


if __name__ == "__main__":
    sys.exit(main())

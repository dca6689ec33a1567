"""tow_plant_node: the plant of the SIL network; owns /clock and the simulation time.

Thin shell around the SAME core objects as the headless runner: ``ClosedLoop`` with the plant
only (``observe()`` = scenario schedule + ``Plant.outputs()``, ``advance(cmd)`` = ``Plant.step``),
the messages of the ``tow_sim.wire`` groups for the truth topics (as CDR bytes from
tow_msgs_py.fastcdr: ``common.plant_state_cdr`` ...).  Per control period k (t_k = k / f_c):

  1. observe; publish /clock (t_k), the truth topics stamped t_k, /tow/scene when due;
  2. lockstep: wait (wall timeout ``network.lockstep_timeout_s``) for /tow/autopilot/surface_cmd
     stamped t_k and /tug/tow_point_trajectory stamped t_k; realtime: publish at the wall time
     of t_k, never wait, use the newest valid command when the period ends;
  3. cross-check the tow point samples against the tug core evaluated here (exact equality:
     the tug motion is prescribed a priori from the same config, and ENU<->NED is a signed
     permutation);
  4. ``advance(cmd)`` to t_k+1.

Bad surface commands (docs/interfaces.md 6.2: bad_names, bad_length, non_finite - the reasons of
tow_msgs_py.convert.SurfaceCmdError - and bad_stamp, split into past and future) are rejected;
deflections beyond the actuator limits (actuator.limits_rad) are clamped to it (out_of_range); each is counted
and reported on /diagnostics; the failsafe command (network.failsafe) is used when no valid
command of the tick arrived.

Run alone:  tow_plant_node --ros-args --params-file DIR/params/plant.yaml
"""
from __future__ import annotations

import dataclasses
import math
import sys
import time
from types import SimpleNamespace

import numpy as np

from ..runstats import RunStats
from .common import (Every, Runtime, cable_points_cdr, emit, fail, load_cfg, network_cfg,
                     plant_state_cdr, run_main, trajectory_deviation, tug_samples)
from tow_msgs_py.topics import REJECT_REASONS   # docs/interfaces.md 6.2


def scene_markers(out, t_ns: int, vehicle_length_m: float) -> list:
    """The three markers of /tow/scene as field dicts (tow_msgs_py.fastcdr.marker_array_cdr):
    tug (arrow), cable (line strip P..vehicle), vehicle (arrow along its body x axis), in map.
    Positions/orientations through tow_msgs_py.frames."""
    from tow_msgs_py import frames as F
    from tow_msgs_py import topics as TP

    def pose(pos_ned, quat_ned_frd):
        p = F.ned_to_enu(np.asarray(pos_ned, float))
        q = F.quat_ned_frd_to_enu_flu(F.quat_normalize(np.asarray(quat_ned_frd, float)))
        return (float(p[0]), float(p[1]), float(p[2]), float(q[1]), float(q[2]), float(q[3]),
                float(q[0]))

    base = {"t_ns": t_ns, "frame_id": TP.MAP, "action": 0}         # Marker.ADD
    nodes = np.asarray(out.node_pos_ned)[::-1]
    seg = getattr(out, "extra", None) or {}
    seg = seg.get("segment_lengths") if isinstance(seg, dict) else None
    if seg is not None and len(seg) > 1 and seg[-1] == 0.0:
        pts = nodes          # a broken cable (its top segment length is 0): the line starts at the free end
    else:
        pts = np.vstack([np.asarray(out.tug.p_pos_ned)[None, :], nodes])
    return [
        {**base, "ns": "tug", "id": 0, "type": 0, "pose": pose(out.tug.pos_ned, out.tug.quat),
         "scale": (12.0, 2.0, 2.0), "color": (0.2, 0.4, 1.0, 1.0)},           # Marker.ARROW
        {**base, "ns": "cable", "id": 1, "type": 4, "scale": (0.2, 0.0, 0.0),   # LINE_STRIP
         "color": (0.9, 0.9, 0.9, 1.0),
         "points": [(float(a), float(b), float(c)) for a, b, c in F.ned_to_enu(pts)]},
        {**base, "ns": "tow_target", "id": 2, "type": 0, "pose": pose(out.veh_pos_ned, out.veh_quat),
         "scale": (float(vehicle_length_m), 0.3, 0.3), "color": (1.0, 0.4, 0.1, 1.0)},
    ]


def scene_message(out, t_ns: int, vehicle_length_m: float):
    """visualization_msgs/MarkerArray of :func:`scene_markers` built with rclpy (the reference
    of the CDR the plant publishes: tests/test_fastcdr_decode.py)."""
    from geometry_msgs.msg import Point
    from visualization_msgs.msg import Marker, MarkerArray

    from tow_msgs_py.convert import stamp_from_ns

    out_m = []
    for d in scene_markers(out, t_ns, vehicle_length_m):
        m = Marker()
        m.header.stamp = stamp_from_ns(d["t_ns"])
        m.header.frame_id = d["frame_id"]
        m.ns, m.id, m.type, m.action = d["ns"], d["id"], d["type"], d["action"]
        px, py, pz, qx, qy, qz, qw = d.get("pose", (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0))
        m.pose.position.x, m.pose.position.y, m.pose.position.z = px, py, pz
        m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z = qx, qy, qz
        m.pose.orientation.w = qw
        m.scale.x, m.scale.y, m.scale.z = d["scale"]
        m.color.r, m.color.g, m.color.b, m.color.a = d["color"]
        m.points = [Point(x=a, y=b, z=c) for a, b, c in d.get("points", ())]
        out_m.append(m)
    return MarkerArray(markers=out_m)


def scene_cdr(out, t_ns: int, vehicle_length_m: float) -> bytes:
    """:func:`scene_message` as CDR bytes (tow_msgs_py.fastcdr.marker_array_cdr)."""
    from tow_msgs_py import fastcdr as X
    return X.marker_array_cdr(scene_markers(out, t_ns, vehicle_length_m))


def main(argv=None) -> int:
    return run_main(lambda: _main(argv))


def _main(argv) -> int:
    rt = Runtime("plant", argv, extra_params={"tug_node": True, "truth_every_tick": True,
                                              "progress_interval_s": 0.5, "recorder_lag_ticks": 0,
                                              "end_timeout_s": 20.0, "external_fc": False})
    from tow_msgs_py import convert as C
    from tow_msgs_py import external as E
    from tow_msgs_py import fastcdr as X
    from tow_msgs_py import fastcdr_decode as D
    from tow_msgs_py import topics as TP

    from ..closedloop import ClosedLoop

    cfg = load_cfg(rt)
    net = network_cfg(cfg)
    rate = cfg.sim.control_rate_hz
    if abs(cfg.record.clock_rate_hz - rate) > 1e-9:
        fail(f"record.clock_rate_hz: the network needs /clock every control tick "
             f"({cfg.record.clock_rate_hz} != sim.control_rate_hz {rate})")
    # the plant alone: the same ClosedLoop methods the headless runner calls (observe, advance)
    pcfg = dataclasses.replace(cfg, sensors=None, autopilot=None,
                               controls=dataclasses.replace(cfg.controls, mode="fixed"))
    t_setup0 = time.perf_counter()
    loop = ClosedLoop(pcfg, cfg.seed)
    setup_s = time.perf_counter() - t_setup0
    truth_every = bool(rt.p["truth_every_tick"])
    every_state = Every(cfg.record.state_rate_hz, rate)
    every_cable = Every(cfg.record.cable_rate_hz, rate)
    every_scene = Every(net.scene_rate_hz, rate)
    every_diag = Every(net.diagnostics_rate_hz, rate)
    lim = np.array(cfg.actuator.limits_rad)   # (aileron, elevator, rudder)
    trim_cmd = loop.trim.commands.copy()

    for t in TP.published_by("plant", faults=loop.faults is not None):
        rt.publisher(t)

    st = SimpleNamespace(
        tick_ns=0, cmd=None, traj=None, last_valid=None, last_valid_ns=-1, answered=False,
        held_ticks=0, fc_lost=None, had_writer=False,
        rejected={r: 0 for r in REJECT_REASONS}, stamp_past=0, stamp_future=0, clamped=0, late=0, missing=0, timeouts=0,
        failsafe_ticks=0, traj_missing=0, traj_mismatch=0, traj_max_dev=0.0,
        reported={}, error=None, overruns=0)

    def report(reason: str, message: str, count: int) -> None:
        """A WARN on /diagnostics per event, at most one per reason every 10 ticks (the periodic
        diagnostic carries the counts)."""
        k = int(round(st.tick_ns * rate / 1e9))
        last = st.reported.get(reason)
        if last is None or k - last >= 10:
            st.reported[reason] = k
            rt.diag("WARN", message, {"reason": reason, "count": count, "tick": k})

    def report_reject(reason: str, detail: str) -> None:
        st.rejected[reason] += 1
        report(reason, f"rejected surface command ({reason}): {detail}", st.rejected[reason])

    # an outside flight computer's commands: rclpy's deserializer (any encapsulation: XCDR2,
    # big endian; tow_msgs_py.external); ours (tow_msgs_py.fastcdr bytes): the fast path
    parse_cmd = E.parse_surface_cmd if rt.p["external_fc"] else D.parse_surface_cmd

    def on_cmd(msg):
        try:
            d = parse_cmd(msg)
        except C.SurfaceCmdError as exc:
            report_reject(exc.reason, str(exc))
            # lockstep: a command stamped with the tick the plant waits for is that tick's
            # answer even when its content is rejected (docs/interfaces.md 6.2): the wait ends
            # at once and the held command is applied (not a timeout)
            if rt.lockstep and not st.answered:
                try:
                    t_bad = D.decode_header_stamp_ns(msg)
                except Exception:  # noqa: BLE001 - not even a header: no stamp, no answer
                    t_bad = None
                if t_bad == st.tick_ns:
                    st.answered = True
            return
        except D.CdrDecodeError as exc:      # not a JointState at all (E.ExternalDecodeError names why)
            report("undecodable", f"undecodable surface command: {exc}", 1)
            return
        t_cmd = d["t_ns"]
        if rt.lockstep and st.answered and t_cmd == st.tick_ns:
            # a second command for a tick already answered: the plant no longer waits for
            # that tick, so its stamp is a past one (the first answer decides, whatever the
            # arrival timing: deterministic)
            st.stamp_past += 1
            report_reject("bad_stamp", f"stamp {t_cmd} ns of a tick already answered (past)")
            return
        if t_cmd > st.tick_ns:
            st.stamp_future += 1
            report_reject("bad_stamp", f"stamp {t_cmd} ns ahead of the tick {st.tick_ns} ns (future)")
            return
        defl = d["defl_cmd"]
        if np.any(np.abs(defl) > lim):
            st.clamped += 1
            report("out_of_range", f"surface command {defl.tolist()} beyond +-{lim.tolist()} rad: clamped "
                                   f"(out_of_range)", st.clamped)
            defl = np.clip(defl, -lim, lim)
        if t_cmd < st.tick_ns:
            if rt.lockstep:
                st.stamp_past += 1
                report_reject("bad_stamp", f"stamp {t_cmd} ns behind the tick {st.tick_ns} ns (past)")
                return
            st.late += 1                      # realtime: late, but the newest we have
            if t_cmd > st.last_valid_ns:
                st.last_valid, st.last_valid_ns = defl, t_cmd
            return
        st.cmd = defl
        st.answered = True
        st.last_valid, st.last_valid_ns = defl, t_cmd

    def on_traj(msg):
        try:
            t_traj, _frame, samples = D.tow_point_samples(msg)
            d = {"t_ns": t_traj, "samples": samples}
        except ValueError as exc:
            rt.diag("ERROR", f"bad tow point trajectory: {exc}")
            return
        if d["t_ns"] == st.tick_ns and st.traj is None:
            # checked on arrival, while the plant waits for the command (off the critical path)
            compare_traj(int(round(st.tick_ns * rate / 1e9)), d)
            st.traj = d

    rec = SimpleNamespace(clock=0, waits=0, wait_s=0.0, gave_up=0)

    def on_diag(msg):
        if b"tow_recorder" not in msg:       # the other nodes' diagnostics: not decoded
            return
        try:
            arr = D.decode_diagnostic_array(msg)
        except ValueError:
            return
        for stt in arr.status:
            if stt.name == "tow_recorder":
                for kv in stt.values:
                    if kv.key == "recorded_clock":
                        rec.clock = max(rec.clock, int(kv.value))

    # raw subscriptions decoded by tow_msgs_py.fastcdr_decode (the convert parsers' values and
    # checks, without building rclpy messages)
    rt.subscription(TP.SURFACE_CMD, on_cmd, raw=True)
    lag_max = int(rt.p["recorder_lag_ticks"])
    if lag_max > 0:
        rt.subscription(TP.DIAGNOSTICS, on_diag, raw=True)
    if rt.p["tug_node"]:
        rt.subscription(TP.TUG_TRAJECTORY, on_traj, raw=True)

    def compare_traj(k: int, d: dict) -> None:
        mine = tug_samples(loop.plant.tug, cfg, k)
        same_times, dev = trajectory_deviation(mine, d["samples"])
        st.traj_max_dev = max(st.traj_max_dev, dev)
        if not same_times or dev != 0.0:
            st.traj_mismatch += 1
            if st.traj_mismatch == 1:
                rt.diag("ERROR", f"tow point trajectory of t={k / rate:.3f} s differs from the "
                                 f"plant's tug core (max deviation {dev:.3g}, samples "
                                 f"{len(d['samples'])} vs {len(mine)})")

    def check_traj(k: int) -> None:
        if st.traj is None:
            st.traj_missing += 1
            if st.traj_missing == 1:
                rt.diag("WARN", f"no tow point trajectory for t={k / rate:.3f} s; the plant uses "
                                f"its own tug core (same prescription)")

    FC_CHECK_S = 0.25
    cmd_sub = rt.subs[TP.SURFACE_CMD]

    def cmd_writers() -> int:
        try:
            return cmd_sub.get_publisher_count()
        except Exception:  # noqa: BLE001
            return 0

    def fc_lost(k: int) -> None:
        """The flight computer's writer is gone (its process ended or lost its DDS
        participant): loud, once; network.on_timeout decides whether the run goes on."""
        st.fc_lost = {"t_s": k / rate, "tick": k}
        msg = (f"flight computer lost: no writer of {TP.SURFACE_CMD} matched at t={k / rate:.3f} s; "
               f"failsafe '{net.failsafe}', network.on_timeout={net.on_timeout}")
        rt.diag("ERROR", msg, {"tick": k})
        emit("fc_lost", t=k / rate, tick=k, message=msg)

    def failsafe_cmd():
        if net.failsafe == "neutral":
            return np.zeros(3)
        return (st.last_valid if st.last_valid is not None else trim_cmd).copy()

    stats = RunStats(loop.plant)       # the headless runner's per-run statistics, same keys

    def publish_truth(k: int, t_ns: int, out) -> None:
        rt.publish(TP.CLOCK, X.clock_cdr(t_ns))
        if truth_every or every_state(k):
            for topic, data in plant_state_cdr(out, t_ns):
                rt.publish(topic, data)
        if truth_every or every_cable(k):
            topic, data = cable_points_cdr(out, t_ns)
            rt.publish(topic, data)
        if every_scene(k):
            rt.publish(TP.SCENE, scene_cdr(out, t_ns, cfg.vehicle.length_m))
        if loop.faults is not None and not loop.done():
            fst = loop.fault_statuses()           # the ticks the headless runner records it
            if fst is not None:
                rt.publish(TP.FAULTS, X.diagnostic_array_cdr(t_ns, fst))

    def periodic_diag(k: int) -> None:
        rt.diag("OK", "running", {
            "tick": k, **st.rejected, "out_of_range": st.clamped,
            "timeouts": st.timeouts, "late": st.late, "missing": st.missing,
            "tug_trajectory_missing": st.traj_missing, "tug_trajectory_mismatch": st.traj_mismatch})

    # first calls of the integration kernels load them from the numba cache (~25 ms): on a
    # throw-away copy now, not in the first period (a real-time deadline)
    import copy
    warm = copy.deepcopy(loop)
    warm.observe()
    warm.advance(trim_cmd.copy())
    del warm
    rt.start()
    if not rt.wait_ready():
        return rt.finish(0, interrupted=True)
    emit("started")
    t_wall0 = time.perf_counter()
    last_progress = t_wall0
    period_wall = 1.0 / (rate * net.realtime_speed)
    jitter = []
    budget = 0.0005
    compute_ema = 0.0
    tc0 = t_wall0
    wait_s = 0.0
    interrupted = False
    k = 0
    while True:
        t_ns = C.tick_ns(k, rate)
        if lag_max > 0 and rt.lockstep and (k + 1) - rec.clock > lag_max:
            # the recorder must not fall more than lag_max ticks behind (it would lose samples
            # once a writer's KEEP_LAST 100 history wraps): wait for its progress report
            tw0 = time.perf_counter()
            rec.waits += 1
            if not rt.spin_until(lambda: (k + 1) - rec.clock <= lag_max, float(rt.p["end_timeout_s"])):
                if rt.stopping:
                    interrupted = True
                    break
                rec.gave_up += 1
                rt.diag("WARN", f"recorder {k - rec.clock} ticks behind after "
                                f"{rt.p['end_timeout_s']} s; going on (it may miss samples)")
            rec.wait_s += time.perf_counter() - tw0
            wait_s += time.perf_counter() - tw0
        st.tick_ns = t_ns
        st.cmd = None            # nothing stamped t_k can have been accepted before this point
        st.answered = False
        rt.sim_ns = t_ns
        out = loop.observe()
        stats.update(out)
        if not rt.lockstep:
            if k > 0:   # compute budget before a tick: advance + observe (smoothed), with margin
                used = time.perf_counter() - tc0
                compute_ema = used if k == 1 else 0.95 * compute_ema + 0.05 * used
                budget = min(0.25 * period_wall, 2.0 * compute_ema + 0.0003)
            target = t_wall0 + k * period_wall
            now = time.perf_counter()
            if now < target:
                rt.spin_until(lambda: time.perf_counter() >= target - 0.0003,
                              max(0.0, target - 0.0003 - now))
                while time.perf_counter() < target:
                    pass
            now = time.perf_counter()
            jitter.append(now - target)
            if now - target > period_wall:
                st.overruns += 1
        publish_truth(k, t_ns, out)
        if every_diag(k):
            periodic_diag(k)
        if loop.done():
            break
        if rt.stopping:
            interrupted = True
            break
        if rt.lockstep:
            need_traj = bool(rt.p["tug_node"])
            tw0 = time.perf_counter()
            # tick 0: the flight computer (and the tug) matched, but may still be finishing its
            # start-up (imports, first-call caches) -- wait up to the start-up timeout once
            wait_limit = (net.lockstep_timeout_s if k > 0
                          else max(net.lockstep_timeout_s, net.startup_timeout_s))
            gone = st.fc_lost is not None and cmd_writers() == 0   # still lost: no wait for it
            have = (lambda: (st.answered or gone) and (st.traj is not None or not need_traj))
            # the first slice is the normal case; past it, also watch the flight computer's
            # writer: one that is gone (unmatched) cannot answer, waiting for it is pointless
            ok = rt.spin_until(have, min(wait_limit, FC_CHECK_S))
            while not ok and not rt.stopping and time.perf_counter() - tw0 < wait_limit:
                if not gone and st.had_writer and cmd_writers() == 0:
                    gone = True
                    fc_lost(k)
                ok = rt.spin_until(have, min(FC_CHECK_S, wait_limit - (time.perf_counter() - tw0)))
            if not st.had_writer:
                st.had_writer = cmd_writers() > 0
            wait_s += time.perf_counter() - tw0
            if rt.stopping and not ok:
                interrupted = True
                break
            if st.cmd is None and st.fc_lost is not None and net.on_timeout == "stop":
                st.timeouts += 1
                st.missing += 1
                st.failsafe_ticks += 1
                st.error = (f"flight computer lost at t={st.fc_lost['t_s']:.3f} s (no writer of "
                            f"{TP.SURFACE_CMD} matched); stopped (network.on_timeout=stop)")
                break
            if st.cmd is None and st.answered:
                # the tick's command was rejected for its content: the held command (the last
                # valid one, the trim deflections before the first), whatever network.failsafe
                st.held_ticks += 1
                cmd = (st.last_valid if st.last_valid is not None else trim_cmd).copy()
            elif st.cmd is None:
                st.timeouts += 1
                st.missing += 1
                st.failsafe_ticks += 1
                rt.diag("WARN", f"failsafe: no valid surface command stamped t={k / rate:.3f} s "
                                f"within {wait_limit} s; applying '{net.failsafe}'",
                        {"tick": k, "timeouts": st.timeouts, "failsafe": net.failsafe})
                if net.on_timeout == "stop":
                    st.error = (f"lockstep timeout at t={k / rate:.3f} s (no surface command); "
                                f"stopped (network.on_timeout=stop)")
                    break
                cmd = failsafe_cmd()
            else:
                cmd = st.cmd
        else:
            # realtime: collect commands until just before the next tick's wall time
            target_next = t_wall0 + (k + 1) * period_wall - budget
            rt.spin_until(lambda: time.perf_counter() >= target_next,
                          max(0.0, target_next - time.perf_counter()))
            if st.cmd is None:
                st.missing += 1
                st.failsafe_ticks += 1
                cmd = st.last_valid.copy() if (st.last_valid is not None and net.failsafe == "hold") \
                    else failsafe_cmd()
            else:
                cmd = st.cmd
        check_traj(k)
        st.cmd = None
        st.traj = None
        tc0 = time.perf_counter()
        loop.advance(cmd)
        k += 1
        now = time.perf_counter()
        if now - last_progress >= float(rt.p["progress_interval_s"]):
            last_progress = now
            emit("progress", t=loop.t, wall=now - t_wall0)
    wall = time.perf_counter() - t_wall0
    o = loop.plant.outputs()
    jit = np.asarray(jitter) * 1e3 if jitter else None
    phys = {
        "sim_time_s": loop.t, "loop_wall_time_s": wall, "setup_time_s": setup_s,
        "real_time_factor": loop.t / max(wall, 1e-9), "ticks": k,
        "control_rate_hz": rate, "plant_dt_s": cfg.sim.plant_dt_s, "integrator": cfg.sim.integrator,
        "n_masses_final": loop.plant.n, "reel_length_final_m": o.reel_length,
        "events": [{"t": e.t, "kind": e.kind, "n_after": e.n_after,
                    "momentum_change_Ns": e.momentum_change_Ns} for e in loop.plant.events],
        "max_projection_residual": loop.plant.max_projection_residual,
        **stats.summary(cfg.cable.tension_model),
        "final_phi_t_deg": math.degrees(o.cable_phi_t),
        "final_theta_t_deg": math.degrees(o.cable_theta_t),
        "final_vehicle_pos_ned_m": o.veh_pos_ned.tolist(),
        "trim": loop.trim.to_json(),
    }
    if loop.faults is not None:
        phys["faults"], phys["fault_warnings"] = loop.faults.summary()
    cmds = {"rejected": {**st.rejected, "bad_stamp_past": st.stamp_past,
                         "bad_stamp_future": st.stamp_future},
            "rejected_total": sum(st.rejected.values()), "out_of_range": st.clamped, "late": st.late, "missing": st.missing,
            "lockstep_timeouts": st.timeouts, "failsafe_ticks": st.failsafe_ticks,
            "held_ticks": st.held_ticks}
    timing = {"lockstep_wait_s": wait_s, "plant_busy_s": wall - wait_s} if rt.lockstep else None
    if jit is not None and len(jit):
        timing = {"jitter_ms_p50": float(np.percentile(jit, 50)),
                  "jitter_ms_p99": float(np.percentile(jit, 99)),
                  "jitter_ms_max": float(np.max(jit)), "overruns": st.overruns}
    if timing is not None and lag_max > 0:
        timing.update({"recorder_waits": rec.waits, "recorder_wait_s": rec.wait_s,
                       "recorder_gave_up": rec.gave_up})
    return rt.finish(0, interrupted=interrupted, error=st.error, physics=phys, commands=cmds,
                     flight_computer_lost=st.fc_lost,
                     tug_trajectory={"missing": st.traj_missing, "mismatch": st.traj_mismatch,
                                     "max_deviation": st.traj_max_dev},
                     timing=timing)


if __name__ == "__main__":
    sys.exit(main())

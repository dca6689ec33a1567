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
command of the tick arrived.  These parts are units without DDS (tow_sim.plantloop: CommandGate,
LockstepWait, RealtimePacer, RecorderBackpressure; tests/test_plantloop.py); the node class wires
them to the topics.

Run alone:  tow_plant_node --ros-args --params-file DIR/params/plant.yaml
"""
from __future__ import annotations

import copy
import dataclasses
import sys
import time

import numpy as np

from tow_msgs_py import convert as C
from tow_msgs_py import external as E
from tow_msgs_py import fastcdr as X
from tow_msgs_py import fastcdr_decode as D
from tow_msgs_py import frames as F
from tow_msgs_py import topics as TP
from tow_runtime.node import TowNode
from tow_runtime.process import emit, fail
from tow_runtime.timing import Every

from ..closedloop import ClosedLoop
from ..core.faults import SilenceExplainer, kill_tick
from ..plantloop import CommandGate, LockstepWait, RealtimePacer, RecorderBackpressure
from ..runstats import RunStats
from ..runsummary import physics_summary
from .common import (cable_points_cdr, load_cfg, network_cfg, plant_state_cdr, same_trajectory_bytes,
                     trajectory_deviation, tug_samples)


def scene_markers(out, t_ns: int, vehicle_length_m: float) -> list:
    """The three markers of /tow/scene as field dicts (tow_msgs_py.fastcdr.marker_array_cdr):
    tug (arrow), cable (line strip P..vehicle), vehicle (arrow along its body x axis), in map.
    Positions/orientations through tow_msgs_py.frames."""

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
    return X.marker_array_cdr(scene_markers(out, t_ns, vehicle_length_m))


class PlantNode(TowNode):
    ROLE = "plant"
    PARAMS = {"tug_node": True, "truth_every_tick": True, "progress_interval_s": 0.5,
              "recorder_lag_ticks": 0, "end_timeout_s": 20.0, "external_fc": False}

    def configure(self) -> None:
        rt = self.rt
        self.cfg = cfg = load_cfg(rt)
        self.net = net = network_cfg(cfg)
        self.rate = rate = cfg.sim.control_rate_hz
        if abs(cfg.record.clock_rate_hz - rate) > 1e-9:
            fail(f"record.clock_rate_hz: the network needs /clock every control tick "
                 f"({cfg.record.clock_rate_hz} != sim.control_rate_hz {rate})")
        # the plant alone: the same ClosedLoop methods the headless runner calls (observe, advance)
        pcfg = dataclasses.replace(cfg, sensors=None, autopilot=None,
                                   controls=dataclasses.replace(cfg.controls, mode="fixed"))
        t_setup0 = time.perf_counter()
        self.loop = loop = ClosedLoop(pcfg, cfg.seed)
        self.setup_s = time.perf_counter() - t_setup0
        self.truth_every = bool(rt.p["truth_every_tick"])
        self.every_state = Every(cfg.record.state_rate_hz, rate)
        self.every_cable = Every(cfg.record.cable_rate_hz, rate)
        self.every_scene = Every(net.scene_rate_hz, rate)
        self.every_diag = Every(net.diagnostics_rate_hz, rate)
        self.trim_cmd = loop.trim.commands.copy()
        for t in TP.published_by("plant", faults=loop.faults is not None):
            rt.publisher(t)
        self.gate = CommandGate(cfg.actuator.limits_rad, self.trim_cmd, net.failsafe, rt.lockstep,
                                rate, report=rt.diag,
                                explain=SilenceExplainer(cfg.faults, rate, cfg.sensors is not None),
                                # real time: silent = nothing for lockstep_timeout_s of wall time
                                silent_after_s=None if rt.lockstep else net.lockstep_timeout_s,
                                silent_first_s=net.startup_timeout_s)
        self.traj = None
        self.traj_missing = 0
        self.traj_mismatch = 0
        self.traj_max_dev = 0.0
        self.error = None
        self.interrupted = False
        self.k = 0
        self.stats = RunStats(loop.plant)   # the headless runner's per-run statistics, same keys
        # an outside flight computer's commands: rclpy's deserializer (any encapsulation: XCDR2,
        # big endian; tow_msgs_py.external); ours (tow_msgs_py.fastcdr bytes): the fast path
        self.parse_cmd = E.parse_surface_cmd if rt.p["external_fc"] else D.parse_surface_cmd
        # raw subscriptions decoded by tow_msgs_py.fastcdr_decode (the convert parsers' values
        # and checks, without building rclpy messages)
        rt.subscription(TP.SURFACE_CMD, self.on_cmd, raw=True)
        self.backpressure = RecorderBackpressure(int(rt.p["recorder_lag_ticks"]),
                                                 float(rt.p["end_timeout_s"]), rt.spin_until)
        if self.backpressure.enabled:
            rt.subscription(TP.DIAGNOSTICS, self.on_diag, raw=True)
        if rt.p["tug_node"]:
            rt.subscription(TP.TUG_TRAJECTORY, self.on_traj, raw=True)
        self.cmd_sub = rt.subs[TP.SURFACE_CMD]
        # scheduled kills (docs/faults.md): from a node.tug kill's tick on no trajectory comes
        # (the plant flies the prescribed tug on its own core, as it checks it anyway); from a
        # node.sensors kill's tick no command can (the flight computer answers sensor data
        # only): the plant does not wait for what a scheduled fault has removed
        k_tug, k_sens = (kill_tick(cfg.faults, f"node.{r}", rate)[0] for r in ("tug", "sensors"))
        self.no_traj_from = k_tug if k_tug >= 0 else 1 << 62
        self.no_cmd_from = k_sens if k_sens >= 0 else 1 << 62
        self.waiter = LockstepWait(rt.spin_until, self.cmd_writers, lambda: rt.stopping, self.fc_lost)
        self.pacer = RealtimePacer(1.0 / (rate * net.realtime_speed), rt.spin_until)

    def warm_up(self) -> None:
        """First calls of the integration kernels load them from the numba cache (~25 ms): on a
        throw-away copy now, not in the first period (a real-time deadline)."""
        warm = copy.deepcopy(self.loop)
        warm.observe()
        warm.advance(self.trim_cmd.copy())

    # -- callbacks
    def on_cmd(self, msg) -> None:
        gate = self.gate
        if self.rt.trace is not None:
            self.rt.trace.mark("cmd_in", gate.tick())
        try:
            d = self.parse_cmd(msg)
        except C.SurfaceCmdError as exc:
            stamp = None
            if gate.lockstep and not gate.answered:
                try:
                    stamp = D.decode_header_stamp_ns(msg)
                except Exception:  # noqa: BLE001 - not even a header: no stamp, no answer
                    stamp = None
            gate.reject(exc.reason, str(exc), stamp)
            return
        except D.CdrDecodeError as exc:      # not a JointState at all (E.ExternalDecodeError names why)
            gate.undecodable(str(exc))
            return
        gate.offer(d["t_ns"], d["defl_cmd"])

    def on_traj(self, msg) -> None:
        gate = self.gate
        if self.traj is None:
            # the fast path: our tug node encodes its samples with the same encoder (canonical
            # CDR), so the same values give the same bytes: compare the bytes of the plant's own
            # samples (a finite trajectory: NaN == NaN in bytes but is a mismatch) instead of
            # decoding ~1 kB and comparing 99 floats; anything else takes the path below
            if same_trajectory_bytes(msg, gate.tick_ns, lambda: tug_samples(
                    self.loop.plant.tug, self.cfg, gate.tick())):
                self.traj = {"t_ns": gate.tick_ns, "samples": None}
                return
        try:
            t_traj, _frame, samples = D.tow_point_samples(msg)
            d = {"t_ns": t_traj, "samples": samples}
        except ValueError as exc:
            self.rt.diag("ERROR", f"bad tow point trajectory: {exc}")
            return
        if d["t_ns"] == gate.tick_ns and self.traj is None:
            # checked on arrival, while the plant waits for the command (off the critical path)
            self.compare_traj(gate.tick(), d)
            self.traj = d

    def on_diag(self, msg) -> None:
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
                        self.backpressure.progress(int(kv.value))

    # -- the tug cross-check
    def compare_traj(self, k: int, d: dict) -> None:
        mine = tug_samples(self.loop.plant.tug, self.cfg, k)
        same_times, dev = trajectory_deviation(mine, d["samples"])
        self.traj_max_dev = max(self.traj_max_dev, dev)
        if not same_times or dev != 0.0:
            self.traj_mismatch += 1
            if self.traj_mismatch == 1:
                self.rt.diag("ERROR", f"tow point trajectory of t={k / self.rate:.3f} s differs from the "
                                      f"plant's tug core (max deviation {dev:.3g}, samples "
                                      f"{len(d['samples'])} vs {len(mine)})")

    def check_traj(self, k: int) -> None:
        if self.traj is None:
            self.traj_missing += 1
            if self.traj_missing == 1:
                self.rt.diag("WARN", f"no tow point trajectory for t={k / self.rate:.3f} s; the plant "
                                     f"uses its own tug core (same prescription)")

    # -- the flight computer
    def cmd_writers(self) -> int:
        try:
            return self.cmd_sub.get_publisher_count()
        except Exception:  # noqa: BLE001
            return 0

    def fc_lost(self, k: int) -> None:
        """The flight computer's writer is gone (its process ended or lost its DDS
        participant): loud, once; network.on_timeout decides whether the run goes on."""
        rate, net = self.rate, self.net
        self.waiter.lost = {"t_s": k / rate, "tick": k}
        msg = (f"flight computer lost: no writer of {TP.SURFACE_CMD} matched at t={k / rate:.3f} s; "
               f"failsafe '{net.failsafe}', network.on_timeout={net.on_timeout}")
        self.rt.diag("ERROR", msg, {"tick": k})
        emit("fc_lost", node=self.rt.name, t=k / rate, tick=k, message=msg)

    def fc_silent(self, k: int, wait_limit: float) -> None:
        """Tick k timed out and no scheduled fault explains it: the flight computer went silent
        (matched, not answering): loud, once; the run fails (the launcher), on_timeout decides
        whether it flies on."""
        net = self.net
        if self.rt.lockstep:
            what = (f"no surface command stamped t={k / self.rate:.3f} s within {wait_limit:g} s "
                    f"(network.lockstep_timeout_s)")
        else:
            what = (f"real time: nothing on {TP.SURFACE_CMD} for {wait_limit:g} s "
                    f"(network.lockstep_timeout_s) up to t={k / self.rate:.3f} s")
        msg = (f"flight computer silent: {what} and no scheduled fault explains it; "
               f"the run fails (failsafe '{net.failsafe}', network.on_timeout={net.on_timeout})")
        self.rt.diag("ERROR", msg, {"tick": k})
        emit("fc_silent", node=self.rt.name, t=k / self.rate, tick=k, message=msg)

    # -- publishing
    def publish_truth(self, k: int, t_ns: int, out) -> None:
        rt, loop = self.rt, self.loop
        rt.publish(TP.CLOCK, X.clock_cdr(t_ns))
        if self.truth_every or self.every_state(k):
            for topic, data in plant_state_cdr(out, t_ns):
                rt.publish(topic, data)
        if self.truth_every or self.every_cable(k):
            topic, data = cable_points_cdr(out, t_ns)
            rt.publish(topic, data)
        if self.every_scene(k):
            rt.publish(TP.SCENE, scene_cdr(out, t_ns, self.cfg.vehicle.length_m))
        if loop.faults is not None and not loop.done():
            fst = loop.fault_statuses()           # the ticks the headless runner records it
            if fst is not None:
                rt.publish(TP.FAULTS, X.diagnostic_array_cdr(t_ns, fst))

    def periodic_diag(self, k: int) -> None:
        self.rt.diag("OK", "running", {
            "tick": k, **self.gate.diag_values(),
            "tug_trajectory_missing": self.traj_missing, "tug_trajectory_mismatch": self.traj_mismatch})

    # -- the loop
    def lockstep_command(self, k: int):
        """Wait for tick k's answer; the command to apply, or None to end the run."""
        rt, net, gate, waiter = self.rt, self.net, self.gate, self.waiter
        need_traj = bool(rt.p["tug_node"]) and k < self.no_traj_from
        # tick 0: the flight computer (and the tug) matched, but may still be finishing its
        # start-up (imports, first-call caches) -- wait up to the start-up timeout once
        wait_limit = (net.lockstep_timeout_s if k > 0
                      else max(net.lockstep_timeout_s, net.startup_timeout_s))
        gone = waiter.still_lost() or k >= self.no_cmd_from      # still lost: no wait for it
        ok = waiter.wait(k, lambda gone: (gate.answered or gone) and (self.traj is not None or not need_traj),
                         wait_limit, gone)
        if rt.stopping and not ok:
            self.interrupted = True
            return None
        if gate.cmd is None and waiter.lost is not None and net.on_timeout == "stop":
            gate.timeout()
            self.error = (f"flight computer lost at t={waiter.lost['t_s']:.3f} s (no writer of "
                          f"{TP.SURFACE_CMD} matched); stopped (network.on_timeout=stop)")
            return None
        cmd, outcome = gate.lockstep_command()
        if outcome == "failsafe":
            rt.diag("WARN", f"failsafe: no valid surface command stamped t={k / self.rate:.3f} s "
                            f"within {wait_limit} s; applying '{net.failsafe}'",
                    {"tick": k, "timeouts": gate.timeouts, "failsafe": net.failsafe})
            if gate.silent is not None and gate.silent["tick"] == k and waiter.lost is None:
                self.fc_silent(k, wait_limit)
            if net.on_timeout == "stop":
                self.error = (f"lockstep timeout at t={k / self.rate:.3f} s (no surface command); "
                              f"stopped (network.on_timeout=stop)")
                return None
        return cmd

    def run(self) -> None:
        rt, loop, gate, pacer, bp = self.rt, self.loop, self.gate, self.pacer, self.backpressure
        emit("started", node=rt.name)
        self.t_wall0 = t_wall0 = time.perf_counter()
        last_progress = t_wall0
        pacer.start(t_wall0)
        k = 0
        while True:
            t_ns = C.tick_ns(k, self.rate)
            if rt.lockstep and bp.behind(k):
                # the recorder must not fall more than lag_max ticks behind (it would lose
                # samples once a writer's KEEP_LAST 100 history wraps): wait for its progress
                res = bp.wait(k, lambda: rt.stopping)
                if res == "stopped":
                    self.interrupted = True
                    break
                if res == "gave_up":
                    rt.diag("WARN", f"recorder {k - bp.recorded} ticks behind after "
                                    f"{rt.p['end_timeout_s']} s; going on (it may miss samples)")
            gate.begin_tick(t_ns)
            rt.sim_ns = t_ns
            out = loop.observe()
            self.stats.update(out)
            if not rt.lockstep:
                pacer.until_tick(k)
            self.publish_truth(k, t_ns, out)
            if rt.trace is not None:
                rt.trace.mark("truth_out", k)
            if self.every_diag(k):
                self.periodic_diag(k)
            if loop.done():
                break
            if rt.stopping:
                self.interrupted = True
                break
            if rt.lockstep:
                cmd = self.lockstep_command(k)
                if cmd is None:
                    break
            else:
                # realtime: collect commands until just before the next tick's wall time
                pacer.collect(k)
                cmd = gate.realtime_command()
                if gate.silent is not None and gate.silent["tick"] == k:
                    self.fc_silent(k, self.net.lockstep_timeout_s)
            self.check_traj(k)
            gate.cmd = None
            self.traj = None
            pacer.compute_started()
            if rt.trace is not None:
                rt.trace.mark("advance", k)
            loop.advance(cmd)
            k += 1
            now = time.perf_counter()
            if now - last_progress >= float(rt.p["progress_interval_s"]):
                last_progress = now
                emit("progress", node=rt.name, t=loop.t, wall=now - t_wall0)
        self.k = k
        self.wall = time.perf_counter() - t_wall0

    def summary(self, ran: bool) -> dict:
        if not ran:
            return {}
        rt, loop, wall = self.rt, self.loop, self.wall
        phys = {**physics_summary(loop, self.stats, self.cfg, loop.plant.outputs(), self.setup_s),
                "loop_wall_time_s": wall, "real_time_factor": loop.t / max(wall, 1e-9),
                "ticks": self.k}
        wait_s = self.waiter.wait_s + self.backpressure.wait_s
        timing = {"lockstep_wait_s": wait_s, "plant_busy_s": wall - wait_s} if rt.lockstep else None
        rt_timing = self.pacer.timing()
        if rt_timing is not None:
            timing = rt_timing
        if timing is not None and self.backpressure.enabled:
            timing.update(self.backpressure.timing())
        return {"interrupted": self.interrupted, "error": self.error, "physics": phys,
                "commands": self.gate.counts(), "flight_computer_lost": self.waiter.lost,
                "tug_trajectory": {"missing": self.traj_missing, "mismatch": self.traj_mismatch,
                                   "max_deviation": self.traj_max_dev},
                "timing": timing}


main = PlantNode.main


if __name__ == "__main__":
    sys.exit(main())

"""tow_autopilot_node: the flight computer of the SIL network (thin rclpy shell).

Subscribes ONLY the four sensor topics (/tow/sensors/imu, vertical_gyro, tension, cable_angle)
and /tow/autopilot/command; publishes /tow/autopilot/surface_cmd (every tick) and
/tow/autopilot/status.  Per tick k it waits for the four sensor messages stamped t_k, rebuilds
the measurement, calls the autopilot core (``Autopilot.step(t_k, meas, operator_cmd)``, the same
object the headless runner calls) and publishes the command stamped t_k.  With
``controls.mode`` trim / fixed it publishes the fixed command each tick instead (triggered by
the sensor messages when a sensors node runs, else by /clock).

This package may not import tow_sim: the autopilot section is built from the scenario YAML tree
with tow_runtime.config, and what the headless runner derives from the plant (the initial trim)
comes in as the parameter ``trim_json`` computed by the launcher.

The node runtime (Runtime, control lines, timing) is tow_runtime's, shared by every tow-sil node.

Run alone:  tow_autopilot_node --ros-args --params-file DIR/params/autopilot.yaml
"""
from __future__ import annotations

import copy
import dataclasses
import json
import os
import signal
import sys

import numpy as np

from tow_msgs_py import convert as C
from tow_msgs_py import external as E
from tow_msgs_py import fastcdr as X
from tow_msgs_py import fastcdr_decode as D
from tow_msgs_py import topics as TP
from tow_runtime.config import ConfigError, apply_overrides, build_section, load_yaml_tree, resolve_path
from tow_runtime.node import TowNode
from tow_runtime.process import emit, fail, log
from tow_runtime.timing import Every, tick_index
from tow_runtime.types import AutopilotCommand, Measurements

from ..core.autopilot import Autopilot
from ..core.config import AutopilotConfig
from ..core.trimtable import TrimTable


def measurement_from_messages(t: float, imu: dict, vg: dict, ten: dict, ang: dict,
                              missing: tuple = ()):
    """The autopilot core's Measurements from the four parsed sensor messages (inverse of
    tow_sim.wire.sensor_messages: only the wire-axis maps of tow_msgs_py, no model).
    ``missing``: the sensor topic keys without a message this tick (their dicts are NaN)."""
    g = imu["gyro_frd"]
    f = imu["specific_force_frd"]
    F = np.asarray(ten["force"], float)
    tn = float(np.linalg.norm(F))
    return Measurements(t=t, p=float(g[0]), q=float(g[1]), r=float(g[2]),
                        fx=float(f[0]), fy=float(f[1]), fz=float(f[2]),
                        phi=float(vg["phi"]), theta=float(vg["theta"]),
                        tension_body_N=F, tension_N=tn,
                        phi_t=float(ang["phi_t"]), theta_t=float(ang["theta_t"]), missing=missing)


_N3 = np.full(3, np.nan)
_NAN_IMU = {"gyro_frd": _N3, "specific_force_frd": _N3}
_NAN_VG = {"phi": np.nan, "theta": np.nan}
_NAN_TEN = {"force": _N3}
_NAN_ANG = {"phi_t": np.nan, "theta_t": np.nan}


def operator_command(d: dict):
    """A parsed /tow/autopilot/command (tow_msgs_py.convert.parse_autopilot_command) as the
    core's AutopilotCommand."""
    kw = {"mode": d["mode"], "phi_t_rad": d["phi_t_rad"], "theta_t_rad": d["theta_t_rad"],
          "delay_s": d["delay_s"] or 0.0, "scas_roll": d["scas"]["roll"],
          "scas_pitch": d["scas"]["pitch"], "scas_yaw": d["scas"]["yaw"]}
    if d.get("maneuver_time_s") is not None:
        kw["maneuver_time_s"] = d["maneuver_time_s"]
    cmd = AutopilotCommand(**kw)
    cmd.validate()
    return cmd


def build_autopilot(scenario: str, overrides: list, initial_trim_rad):
    """AutopilotConfig from the YAML tree (tow_runtime.config; the trim-table path resolved
    relative to the file naming it, as load_scenario does), then the core object."""
    tree = load_yaml_tree(scenario)
    apply_overrides(tree, overrides)
    raw = tree.data.get("autopilot")
    if raw is None:
        raise ConfigError(scenario, "autopilot", "controls.mode=autopilot needs an autopilot section")
    apcfg = build_section(AutopilotConfig, raw, tree, "autopilot")
    table = None
    if apcfg.trim_table:
        p = resolve_path(tree, "autopilot.trim_table", apcfg.trim_table,
                         hint="make it with tow-sil trim-table")
        apcfg = dataclasses.replace(apcfg, trim_table=p)
        table = TrimTable.load(p)
    return Autopilot(apcfg, trim_table=table, initial_trim_rad=initial_trim_rad)


class AutopilotNode(TowNode):
    ROLE = "autopilot"
    PARAMS = {"control_rate_hz": 100.0, "n_ticks": 0, "controls_mode": "", "fixed_cmd_json": "",
              "trim_json": "", "sensors": True, "status_rate_hz": 10.0, "dropouts_json": "[]",
              "kill_at_tick": -1, "kill_fault_id": ""}

    def configure(self) -> None:
        rt, p = self.rt, self.p
        self.rate = rate = float(p["control_rate_hz"])
        self.n_ticks = n_ticks = int(p["n_ticks"])
        mode = p["controls_mode"]
        if mode not in ("trim", "fixed", "autopilot"):
            fail(f"parameter controls_mode: must be trim, fixed or autopilot (got {mode!r})")
        if n_ticks <= 0 or not rate > 0:
            fail("parameters control_rate_hz and n_ticks: required (> 0)")
        trim_cmd = None
        if p["trim_json"]:
            trim_cmd = np.asarray(json.loads(p["trim_json"])["commands"], float)
            if trim_cmd.shape != (3,) or not np.all(np.isfinite(trim_cmd)):
                fail(f"parameter trim_json: commands must be 3 finite numbers ({p['trim_json']!r})")
        self.ap = None
        self.fixed = None
        try:
            if mode == "autopilot":
                if not p["sensors"]:
                    fail("controls.mode=autopilot needs a sensors section")
                if trim_cmd is None:
                    fail("parameter trim_json: required for controls.mode=autopilot (the launcher "
                         "computes the initial trim, as the headless runner does)")
                self.ap = build_autopilot(p["scenario"], rt.overrides, trim_cmd.copy())
            elif mode == "trim":
                if trim_cmd is None:
                    fail("parameter trim_json: required for controls.mode=trim (computed by the launcher)")
                self.fixed = trim_cmd
            else:
                fixed = np.asarray(json.loads(p["fixed_cmd_json"]), float)
                if fixed.shape != (3,) or not np.all(np.isfinite(fixed)):
                    fail(f"parameter fixed_cmd_json: 3 finite numbers (got {p['fixed_cmd_json']!r})")
                self.fixed = fixed
        except ConfigError as exc:
            fail(f"config error: {exc}")
        self.every_status = Every(float(p["status_rate_hz"]), rate)
        self.every_diag = Every(float(p["diagnostics_rate_hz"]), rate)
        for t in TP.published_by("autopilot"):
            rt.publisher(t)
        # raw subscriptions decoded by tow_msgs_py.fastcdr_decode: the convert parsers' values on
        # rclpy messages, bit for bit, without building message objects
        self.parsers = {TP.SENSOR_IMU: lambda m: D.parse_imu(m, covariances=False),
                        TP.SENSOR_VERTICAL_GYRO: D.parse_vertical_gyro,
                        TP.SENSOR_TENSION: D.parse_wrench, TP.SENSOR_CABLE_ANGLE: D.parse_cable_angle}
        self.next_k = 0
        self.buf: dict = {}
        self.pending = None
        self.dropped = 0
        self.commands_ok = 0
        self.commands_bad = 0
        # sensor dropout faults (the launcher's dropouts_json: [[topic, first tick, end tick]]):
        # the topics the sensors node does not publish at a tick; the tick is complete without
        # them and the autopilot core gets them as missing (NaN values, Measurements.missing),
        # as headless
        try:
            self.dropouts = [(str(tp), int(a), int(b)) for tp, a, b in json.loads(p["dropouts_json"])]
        except (ValueError, TypeError) as exc:
            fail(f"parameter dropouts_json: [[topic, first tick, end tick], ...] ({exc})")
        for tp, _a, _b in self.dropouts:
            if tp not in TP.SENSOR_TOPICS:
                fail(f"parameter dropouts_json: {tp!r} is not a sensor topic")
        self.topic_key = dict(zip(TP.SENSOR_TOPICS, ("imu", "vertical_gyro", "tension", "cable_angle")))
        self.kill_at = int(p["kill_at_tick"])
        # the operator command first: the waitset executor takes subscription by subscription in
        # creation order, so a command that arrived with a tick's sensor messages applies to it.
        # raw: an operator's bytes are decoded by rclpy's deserializer (tow_msgs_py.external: any
        # encapsulation; undecodable bytes are a rejected command, not a crash in the executor)
        rt.subscription(TP.AUTOPILOT_COMMAND, self.on_command, raw=True)
        if p["sensors"]:
            for t in TP.SENSOR_TOPICS:
                rt.subscription(t, self.on_sensor(t), raw=True)
        else:
            rt.subscription(TP.CLOCK, self.on_clock, raw=True)

    def warm_up(self) -> None:
        """First calls (lazy imports, first-use paths) on a copy of the autopilot with a made-up
        measurement, before 'go': not in the first period (a real-time deadline)."""
        if self.ap is None:
            return
        try:
            w = copy.deepcopy(self.ap)
            z = np.zeros(3)
            w.step(0.0, measurement_from_messages(
                0.0, {"gyro_frd": z, "specific_force_frd": np.array([0.0, 0.0, -9.8])},
                {"phi": 0.0, "theta": 0.0}, {"force": np.array([100.0, 0.0, 50.0])},
                {"phi_t": 0.0, "theta_t": 0.7}), None)
            X.status_cdr(0, w.status().as_flat_dict())
            X.surface_cmd_cdr(0, z)
        except Exception as exc:  # noqa: BLE001 - only a warm-up
            log(f"autopilot: warm-up skipped ({type(exc).__name__}: {exc})")

    def dropped_at(self, k: int) -> tuple:
        if not self.dropouts:
            return ()
        return tuple(dict.fromkeys(tp for tp, a, b in self.dropouts if a <= k < b))

    def on_tick(self, k: int, t_ns: int, meas) -> None:
        rt = self.rt
        rt.sim_ns = t_ns
        if rt.trace is not None:
            rt.trace.mark("in", k)
        if 0 <= self.kill_at <= k:
            # the scheduled node.autopilot kill fault (docs/faults.md): say so to the launcher
            # (so that the run's verdict knows this death was planned), then die as a crashed
            # flight computer does: SIGKILL, no 'done', the tick's command never sent
            emit("fault_kill", fault=self.p["kill_fault_id"], tick=k, t_s=k / self.rate, sent=rt.sent)
            sys.stdout.flush()
            os.kill(os.getpid(), signal.SIGKILL)
        status = None
        if self.ap is not None:
            op = self.pending
            self.pending = None
            sc = self.ap.step(k / self.rate, meas, op)
            cmd = np.array([sc.aileron, sc.elevator, sc.rudder], float)
            if self.every_status(k):                  # a getter: built only when published
                status = self.ap.status().as_flat_dict()
        else:
            cmd = self.fixed
        rt.publish(TP.SURFACE_CMD, X.surface_cmd_cdr(t_ns, cmd))
        if rt.trace is not None:
            rt.trace.mark("out", k)
        if status is not None and self.every_status(k):
            # the message tow_sim.wire.status_message gives the headless bag
            rt.publish(TP.AUTOPILOT_STATUS, X.status_cdr(t_ns, status))
        if self.every_diag(k):
            rt.diag("OK", "running", {"tick": k, "dropped_ticks": self.dropped,
                                      "operator_commands": self.commands_ok,
                                      "rejected_operator_commands": self.commands_bad})
        self.next_k = k + 1
        if self.next_k >= self.n_ticks:
            self.finished = True

    def on_sensor(self, topic):
        parse = self.parsers[topic]
        rate = self.rate

        def cb(msg):
            d = parse(msg)
            t_ns = d["t_ns"]
            k = tick_index(t_ns, rate)
            if k < self.next_k:
                return                       # a tick already given up
            buf = self.buf
            slot = buf.get(t_ns)
            if slot is None:
                slot = buf[t_ns] = {}
                if self.rt.trace is not None:
                    self.rt.trace.mark("first", k)
            slot[topic] = d
            gone = self.dropped_at(k)
            if len(slot) == 4 - len(gone):
                # ticks older than this one can never complete (reliable, in-order topics)
                for old in [s for s in buf if s < t_ns]:
                    del buf[old]
                    self.dropped += 1
                del buf[t_ns]
                if gone:
                    meas = measurement_from_messages(
                        k / rate, slot.get(TP.SENSOR_IMU, _NAN_IMU),
                        slot.get(TP.SENSOR_VERTICAL_GYRO, _NAN_VG), slot.get(TP.SENSOR_TENSION, _NAN_TEN),
                        slot.get(TP.SENSOR_CABLE_ANGLE, _NAN_ANG),
                        missing=tuple(self.topic_key[tp] for tp in TP.SENSOR_TOPICS if tp in gone))
                else:
                    meas = measurement_from_messages(k / rate, slot[TP.SENSOR_IMU],
                                                     slot[TP.SENSOR_VERTICAL_GYRO],
                                                     slot[TP.SENSOR_TENSION],
                                                     slot[TP.SENSOR_CABLE_ANGLE])
                self.on_tick(k, t_ns, meas)
        return cb

    def on_clock(self, msg) -> None:
        t_ns = D.decode_header_stamp_ns(msg)
        k = tick_index(t_ns, self.rate)
        if self.next_k <= k < self.n_ticks:
            self.on_tick(k, t_ns, None)

    def on_command(self, msg) -> None:
        try:
            cmd = operator_command(E.parse_autopilot_command(msg))
        except (C.CommandError, ValueError) as exc:
            self.commands_bad += 1
            self.rt.diag("WARN", f"rejected operator command: {exc}")
            return
        self.commands_ok += 1
        self.pending = cmd

    def summary(self, ran: bool) -> dict:
        if not ran:
            return {}
        return {"ticks": self.next_k, "dropped_ticks": self.dropped,
                "operator_commands": self.commands_ok,
                "rejected_operator_commands": self.commands_bad}


main = AutopilotNode.main


if __name__ == "__main__":
    sys.exit(main())

"""Bag -> time series of one run (core frames: NED world, FRD body, SI units, radians).

``load_run(path)`` reads a run's MCAP (a file, or a run directory holding ``run.mcap``) in one
pass with ``tow_msgs_py.bag.read_raw`` (deserialising only the analysed topics, as
``read_messages`` does) and the ``tow_msgs_py.convert`` parsers, plus the
run's ``summary.json`` next to the bag if there is one and the bag's rosbag2 ``custom_data``.
Those ROS imports happen inside :func:`load_run` only, so this module (and the rest of
``tow_sim.analysis``) imports without rclpy and works on series built by hand (tests).

Times are the message header stamps (simulation time, s).  Every series is a
:class:`Series` (attribute access to numpy arrays, ``t`` first) or ``None`` when its topic is
absent from the bag.
"""
from __future__ import annotations

import copy
import json
import math
import os
import re
from dataclasses import dataclass, field

import numpy as np

from . import geometry as G

__all__ = ["Series", "Run", "load_run", "find_bag", "read_bag_custom_data", "load_schedule", "classify",
           "scas_state", "KINDS", "NZ_CMD_KEYS", "PHI_T_TARGET_KEYS", "VEHICLE_TENSION_TOPICS"]

#: analysis kinds that select the paper's figures
KINDS = ("roll", "nz_step", "maneuver", "retrieval")

#: /tow/autopilot/status value keys read as the normal-acceleration command, first found wins:
#: (key, factor to m/s^2).  The command is the body-z specific force (FRD, + down), i.e. the
#: same quantity as the accelerometer's z reading.
NZ_CMD_KEYS = (("nz_cmd_mps2", 1.0), ("nz_command_mps2", 1.0), ("nz_cmd", 1.0),
               ("nz_cmd_g", 9.80665))
#: keys giving the Phi_T target: in summary.json (top level or under "target"/"autopilot") and
#: in /tow/autopilot/status values; (key, factor to rad)
PHI_T_TARGET_KEYS = (("phi_t_target_rad", 1.0), ("target_phi_t_rad", 1.0), ("phi_t_cmd_rad", 1.0),
                     ("phi_t_target_deg", math.pi / 180), ("target_phi_t_deg", math.pi / 180),
                     ("phi_t_cmd_deg", math.pi / 180))
#: non-contract topics (WrenchStamped in map) read as the cable force on the vehicle, if present
VEHICLE_TENSION_TOPICS = ("/tow/cable/tension_vehicle", "/tow/cable/vehicle_tension")


class Series(dict):
    """A dict of equal-length numpy arrays with attribute access (``s.t``, ``s.phi``...)."""

    def __getattr__(self, k):
        try:
            return self[k]
        except KeyError:
            raise AttributeError(k) from None

    def __len__(self):
        return len(self["t"]) if "t" in self else 0


@dataclass
class Run:
    """One bag's worth of series.  Cable snapshots: ``cable_t`` (M,) and ``cable_points`` (list of
    (K_i, 3) NED arrays, P first then down to the vehicle; K_i varies during retrieval)."""

    bag: str
    label: str = ""
    scenario: str = ""
    summary: dict | None = None
    custom_data: dict = field(default_factory=dict)
    counts: dict = field(default_factory=dict)
    target: Series | None = None          # t, pos, quat, vel_frd, omega, euler
    tug: Series | None = None             # t, pos, quat, psi
    accel: Series | None = None           # t, acc_ned, specific_force (body, from attitude)
    tension: Series | None = None         # t, force (NED, on the tug), mag
    tension_vehicle: Series | None = None  # t, force (NED), mag (non-contract topic, if any)
    sensor_tension: Series | None = None  # t, force (tug FRD), mag
    reel: Series | None = None            # t, length, rate
    surfaces: Series | None = None        # t, defl (N, 3) aileron, elevator, rudder
    surface_cmd: Series | None = None     # t, defl (N, 3)
    imu: Series | None = None             # t, gyro (N, 3), f (N, 3) FRD
    vgyro: Series | None = None           # t, phi, theta
    cable_angle: Series | None = None     # t, phi_t, theta_t (sensor topic)
    cable_t: np.ndarray | None = None
    cable_points: list = field(default_factory=list)
    status: Series | None = None          # t, mode (object array), level (object), values (list)
    commands: list = field(default_factory=list)   # [(t, parsed command dict | {'error': ...})]
    diagnostics_count: int = 0
    plant_diagnostics: list = field(default_factory=list)  # [(t, level, message, values)] of tow_plant
    read_error: str | None = None
    complete: bool | None = None          # the MCAP footer was reached (False: truncated file)
    truncated_error: str | None = None    # why reading a truncated file stopped
    schedule: dict = field(default_factory=dict)   # from the scenario file, see load_schedule

    # ---------------------------------------------------------------- derived series
    def topics(self) -> set:
        return {k for k, v in self.counts.items() if v}

    def duration(self) -> float:
        ts = [s.t for s in (self.target, self.tug, self.reel, self.tension) if s is not None and len(s)]
        if not ts:
            return 0.0
        return float(max(x[-1] for x in ts) - min(x[0] for x in ts))

    def cable_break_t(self) -> float | None:
        """Simulation time the cable parted at P (fault ``cable: break``), from summary.json (the
        plant's ``events`` kind 'break', else the fault row's ``activated_s``); None: not broken.
        From then on ``cable_points[k][0]`` is P but the cable no longer reaches it: the rest is
        the free chain (docs/interfaces.md, /tow/cable/points)."""
        s = self.summary or {}
        for e in s.get("events") or ():
            if isinstance(e, dict) and e.get("kind") == "break" and e.get("t") is not None:
                return float(e["t"])
        for f in s.get("faults") or ():
            if isinstance(f, dict) and f.get("target") == "cable" and f.get("kind") == "break" \
                    and f.get("activated_s") is not None:
                return float(f["activated_s"])
        return None

    def tug_quat_at(self, t) -> np.ndarray:
        """The tug's attitude quaternion (body->NED) at times ``t``: the /tug/odom sample with the
        same stamp (the truth topics share stamps), else the nearest one; identity without /tug/odom."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self.tug is None or not len(self.tug):
            return np.tile([1.0, 0.0, 0.0, 0.0], (t.size, 1))
        tt = self.tug.t
        k = np.clip(np.searchsorted(tt, t), 1, len(tt) - 1) if len(tt) > 1 else np.zeros(t.size, int)
        if len(tt) > 1:
            k = np.where(np.abs(tt[k - 1] - t) <= np.abs(tt[k] - t), k - 1, k)
        return np.asarray(self.tug.quat, dtype=float)[k]

    def cable_tug_quat(self) -> np.ndarray:
        """Tug attitude at each cable snapshot (:meth:`tug_quat_at`): the axes of Phi_T, Theta_T and
        of the cable projections."""
        if self.cable_t is None:
            return np.zeros((0, 4))
        return self.tug_quat_at(self.cable_t)

    def cable_angles(self) -> Series | None:
        """Phi_T, Theta_T: the sensor topic if present, else computed from the cable points."""
        if self.cable_angle is not None and len(self.cable_angle):
            return Series(t=self.cable_angle.t, phi_t=self.cable_angle.phi_t,
                          theta_t=self.cable_angle.theta_t, source="/tow/sensors/cable_angle")
        return self.cable_angles_from_points()

    def cable_angles_from_points(self) -> Series | None:
        if self.cable_t is None or not len(self.cable_t):
            return None
        qt = self.cable_tug_quat()
        ang = np.array([G.cable_angles_from_points(p, q) for p, q in zip(self.cable_points, qt)])
        return Series(t=self.cable_t, phi_t=ang[:, 0], theta_t=ang[:, 1],
                      source="/tow/cable/points")

    def status_values(self, keys) -> Series | None:
        """Numeric series of the first of ``keys`` ((name, factor) pairs) found in the status."""
        if self.status is None or not len(self.status):
            return None
        for key, fac in keys:
            vals = [v.get(key) for v in self.status["values"]]
            if any(x is not None for x in vals):
                out = np.array([_to_float(x) for x in vals]) * fac
                ok = np.isfinite(out)
                return Series(t=self.status.t[ok], value=out[ok], key=key)
        return None

    def nz_command(self) -> Series | None:
        """N_z command: the status values (NZ_CMD_KEYS), else the scenario file's mission."""
        st = self.status_values(NZ_CMD_KEYS)
        if st is not None and len(st):
            return st
        return self._mission_series("nz_cmd_mps2", 1.0)

    def phi_command(self) -> Series | None:
        """Roll command phi_c: status 'phi_cmd_rad'/'roll_cmd_rad', else the scenario mission."""
        st = self.status_values((("phi_cmd_rad", 1.0), ("roll_cmd_rad", 1.0)))
        if st is not None and len(st):
            return st
        return self._mission_series("phi_cmd_deg", math.pi / 180)

    def _mission_series(self, field_name: str, fac: float) -> Series | None:
        items = [(float(m["t_s"]), m.get(field_name)) for m in self.schedule.get("mission", [])
                 if m.get("mode") in ("scas", "maneuver", "stationkeep")]
        items = [(t, float(v) * fac) for t, v in items if isinstance(v, (int, float))]
        if not items:
            return None
        t = [x[0] for x in items]
        v = [x[1] for x in items]
        tend = self.duration() + (self.target.t[0] if self.target is not None and len(self.target) else 0.0)
        if tend > t[-1]:
            t.append(tend)
            v.append(v[-1])
        return Series(t=np.array(t), value=np.array(v),
                      key=f"{field_name} of the scenario mission ({self.schedule.get('source', '')})")

    def phi_t_target(self, default: float | None = None) -> tuple[float | None, str]:
        """(Phi_T target in rad, where it came from): summary.json, the last operator command
        with a target, the autopilot status, else ``default``."""
        s = self.summary or {}
        for where in (s, s.get("target") or {}, s.get("autopilot") or {}):
            if isinstance(where, dict):
                for key, fac in PHI_T_TARGET_KEYS + (("phi_t_rad", 1.0), ("phi_t_deg", math.pi / 180)):
                    if where is s and key in ("phi_t_rad", "phi_t_deg"):
                        continue          # top-level phi_t_* are not targets
                    v = _to_float(where.get(key))
                    if math.isfinite(v):
                        return v * fac, f"summary.json {key}"
        for t, c in reversed(self.commands):
            v = _to_float(c.get("phi_t_rad")) if isinstance(c, dict) else math.nan
            if math.isfinite(v):
                return v, "/tow/autopilot/command phi_t_rad"
        st = self.status_values(PHI_T_TARGET_KEYS)
        if st is not None and len(st):
            return float(st.value[-1]), f"/tow/autopilot/status {st.key}"
        return default, "default"

    def alpha_beta(self) -> Series | None:
        """alpha, beta from the odometry body velocity (inertial: equal to the air-relative
        angles only without wind or wake)."""
        if self.target is None or not len(self.target):
            return None
        a, b = G.alpha_beta(self.target.vel_frd)
        return Series(t=self.target.t, alpha=a, beta=b)

    def maneuver_start(self) -> float:
        """Time of the first maneuver command or status mode 'maneuver' (the earlier of the two),
        else of the first stationkeep one, else the record start."""
        for modes in (("maneuver",), ("stationkeep",)):
            cand = [float(t) for t, c in self.commands if isinstance(c, dict) and c.get("mode") in modes]
            if self.status is not None and len(self.status):
                cand += [float(t) for t, m in zip(self.status.t, self.status.mode) if m in modes][:1]
            if cand:
                return min(cand)
        ts = [s.t[0] for s in (self.target, self.tug) if s is not None and len(s)]
        return float(min(ts)) if ts else 0.0


def _to_float(x) -> float:
    if x is None or isinstance(x, bool):
        return math.nan
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


# ------------------------------------------------------------------------ reading
def find_bag(path: str) -> str:
    """The MCAP of ``path``: the file itself, or the single/``run.mcap`` file in a directory."""
    if os.path.isdir(path):
        cand = os.path.join(path, "run.mcap")
        if os.path.isfile(cand):
            return cand
        mc = sorted(f for f in os.listdir(path) if f.endswith(".mcap"))
        if len(mc) == 1:
            return os.path.join(path, mc[0])
        raise FileNotFoundError(f"no single .mcap in directory {path} ({len(mc)} found)")
    if not os.path.isfile(path):
        raise FileNotFoundError(f"bag not found: {path}")
    return path


def read_bag_custom_data(path: str) -> dict:
    """``custom_data`` of the last rosbag2 metadata record of an MCAP ({} if none/unreadable)."""
    from tow_runtime.config import yaml_load
    recs = []
    try:
        from mcap.reader import make_reader
        with open(path, "rb") as fh:
            recs = [m for m in make_reader(fh).iter_metadata() if m.name == "rosbag2"]
    except Exception:  # noqa: BLE001 - unfinalised file: scan the stream
        try:
            from mcap.stream_reader import StreamReader
            with open(path, "rb") as fh:
                for rec in StreamReader(fh, record_size_limit=1 << 31).records:
                    if type(rec).__name__ == "Metadata" and rec.name == "rosbag2":
                        recs.append(rec)
        except Exception:  # noqa: BLE001
            pass
    for rec in reversed(recs):
        try:
            meta = yaml_load(rec.metadata.get("serialized_metadata", "")) or {}
            cd = meta.get("custom_data") or {}
            if isinstance(cd, dict):
                return {str(k): str(v) for k, v in cd.items()}
        except Exception:  # noqa: BLE001
            continue
    return {}


def load_schedule(summary: dict | None, bag: str) -> dict:
    """What the bag does not carry, from the scenario file named in summary.json
    (``scenario_file``, absolute or relative to the working directory or to the bag's directory):
    the autopilot mission (commands issued inside the autopilot are not on the wire), the roll
    disturbance start and whether the cable is attached.  {} if there is no such file or it does
    not load.  ``--set`` overrides of the run are not recorded, so this is the file as it is now:
    every value taken from it says so (``source``)."""
    path = (summary or {}).get("scenario_file")
    if not path or not isinstance(path, str):
        return {}
    cands = [path] if os.path.isabs(path) else [os.path.abspath(path),
                                                os.path.join(os.path.dirname(os.path.abspath(bag)), path)]
    for p in cands:
        if os.path.isfile(p):
            break
    else:
        return {}
    try:
        st = os.stat(p)
    except OSError:
        return {}
    # the same file (path, size, mtime) gives the same schedule: loaded once per process (a
    # campaign worker evaluates many runs of one scenario; loading it costs ~20 ms)
    key = (os.path.abspath(p), st.st_size, st.st_mtime_ns)
    hit = _SCHEDULES.get(key)
    if hit is None:
        hit = _SCHEDULES[key] = _schedule_of_file(p)
        while len(_SCHEDULES) > 64:
            _SCHEDULES.pop(next(iter(_SCHEDULES)))
    return copy.deepcopy(hit)


_SCHEDULES: dict = {}


def _schedule_of_file(p: str) -> dict:
    try:
        from tow_sim.core.config import load_scenario
        cfg = load_scenario(p)
    except Exception:  # noqa: BLE001 - a file that no longer loads gives no schedule
        return {}
    out = {"source": os.path.basename(p), "cable_attached": bool(getattr(cfg.cable, "attached", True))}
    d = cfg.disturbance
    if d.roll_moment_Nm:
        out["disturbance_start_s"] = float(d.start_s)
        out["disturbance_roll_moment_Nm"] = float(d.roll_moment_Nm)
    ap = cfg.autopilot
    if ap is not None and getattr(ap, "mission", None):
        out["mission"] = [dict(vars(m)) if not hasattr(m, "__dataclass_fields__")
                          else {k: getattr(m, k) for k in m.__dataclass_fields__} for m in ap.mission]
    return out


def _stack(rows: list, keys: tuple) -> Series | None:
    if not rows:
        return None
    rows.sort(key=lambda r: r["t_ns"])
    # drop duplicate stamps (keep the last received), so t is strictly increasing
    uniq = {}
    for r in rows:
        uniq[r["t_ns"]] = r
    rows = [uniq[k] for k in sorted(uniq)]
    out = Series(t=np.array([r["t_ns"] for r in rows], dtype=np.int64) / 1e9)
    for k in keys:
        out[k] = np.array([r[k] for r in rows], dtype=float)
    return out


def _parsers() -> dict:
    """topic -> parser of the topics :func:`load_run` decodes.  The direct CDR parsers of
    tow_msgs_py.fastcdr_decode: the dicts of convert.parse_*(deserialize_message(...)) bit for
    bit (tests/test_fastcdr_decode.py), 5-10x faster."""
    from tow_msgs_py import fastcdr_decode as D
    from tow_msgs_py import topics as TP
    return {TP.TARGET_ODOM: D.parse_odometry, TP.TUG_ODOM: D.parse_odometry, TP.TARGET_ACCEL: D.parse_accel,
            TP.CABLE_TENSION: D.parse_wrench, TP.SENSOR_TENSION: D.parse_wrench,
            TP.REEL_STATE: D.parse_reel_state, TP.TARGET_SURFACES: D.parse_surfaces,
            TP.SURFACE_CMD: D.parse_surface_cmd, TP.SENSOR_IMU: D.parse_imu,
            TP.SENSOR_VERTICAL_GYRO: D.parse_vertical_gyro, TP.SENSOR_CABLE_ANGLE: D.parse_cable_angle,
            TP.CABLE_POINTS: D.parse_cable_points, TP.AUTOPILOT_STATUS: D.parse_diagnostic_array,
            TP.AUTOPILOT_COMMAND: D.parse_autopilot_command, TP.DIAGNOSTICS: D.parse_diagnostic_array,
            **{t: D.parse_wrench for t in VEHICLE_TENSION_TOPICS}}


def analysed_topics() -> set:
    """The topics :func:`load_run` decodes (the others are only counted)."""
    return set(_parsers())


def load_run(path: str, summary_path: str | None = None, label: str | None = None,
             topics=None, recorded=None) -> Run:
    """Read one run (see module doc).  ``summary_path`` defaults to ``summary.json`` next to the bag.
    ``topics``: decode only these (every topic is still counted); default all the analysed ones.

    ``recorded``: the messages of the bag as its writer kept them in memory (a
    ``tow_sim.recording.Recorder`` made with ``keep=analysed_topics()``: ``kept`` (topic,
    log_ns, CDR bytes) of the analysed topics in file order, ``counts`` of every topic, the
    bag's ``custom_data``), used instead of reading the MCAP: the same bytes through the same
    parsers, so the same Run (tests/test_campaign_eval.py); it saves the MCAP read (pure Python,
    ~1/3 of load_run) in a campaign worker that has just written the bag."""
    from tow_msgs_py import convert as C
    from tow_msgs_py import topics as TP
    from tow_msgs_py.bag import read_raw

    bag = find_bag(path)
    if summary_path is None:
        cand = os.path.join(os.path.dirname(os.path.abspath(bag)), "summary.json")
        summary_path = cand if os.path.isfile(cand) else None
    summary = None
    if summary_path:
        with open(summary_path, encoding="utf-8") as fh:
            summary = json.load(fh)
    custom = read_bag_custom_data(bag) if recorded is None else dict(recorded.custom_data)
    schedule = load_schedule(summary, bag)

    rows: dict[str, list] = {}
    counts: dict[str, int] = {}
    cable: list = []
    status: list = []
    commands: list = []
    plant_diag: list = []
    bag_info: dict = {}
    ndiag = 0
    err = None

    def add(name, d):
        rows.setdefault(name, []).append(d)

    parsers = _parsers()

    if recorded is not None:
        counts.update(recorded.counts)
        bag_info.update(complete=True, error=None)
        source = ((topic, None, log_ns, None, data) for topic, log_ns, data in recorded.kept)
    else:
        source = read_raw(bag, info=bag_info)

    def messages():
        """One pass: count every topic, parse only the ones analysed (not /tow/scene...)."""
        for topic, _tstr, log_ns, _pub, data in source:
            if recorded is None:
                counts[topic] = counts.get(topic, 0) + 1
            p = parsers.get(topic)
            if p is None or (topics is not None and topic not in topics):
                continue
            if topic in (TP.SURFACE_CMD, TP.AUTOPILOT_COMMAND):
                try:
                    yield topic, log_ns, p(data)
                except (C.SurfaceCmdError, C.CommandError) as exc:
                    yield topic, log_ns, exc
                continue
            yield topic, log_ns, p(data)

    try:
        for topic, _log_ns, d in messages():
            if topic == TP.TARGET_ODOM:
                add("target", {"t_ns": d["t_ns"], "pos": d["pos_ned"], "quat": d["quat_ned_frd"],
                               "vel_frd": d["vel_frd"], "omega": d["omega_frd"]})
            elif topic == TP.TUG_ODOM:
                add("tug", {"t_ns": d["t_ns"], "pos": d["pos_ned"], "quat": d["quat_ned_frd"]})
            elif topic == TP.TARGET_ACCEL:
                add("accel", {"t_ns": d["t_ns"], "acc_ned": d["acc_ned"]})
            elif topic == TP.CABLE_TENSION:
                add("tension", {"t_ns": d["t_ns"], "force": d["force"]})
            elif topic in VEHICLE_TENSION_TOPICS:
                add("tension_vehicle", {"t_ns": d["t_ns"], "force": d["force"]})
            elif topic == TP.SENSOR_TENSION:
                add("sensor_tension", {"t_ns": d["t_ns"], "force": d["force"]})
            elif topic == TP.REEL_STATE:
                add("reel", {"t_ns": d["t_ns"], "length": d["length_m"], "rate": d["rate_mps"]})
            elif topic == TP.TARGET_SURFACES:
                add("surfaces", {"t_ns": d["t_ns"], "defl": d["defl"]})
            elif topic == TP.SURFACE_CMD:
                if isinstance(d, Exception):
                    continue      # malformed commands are counted by the plant (summary.json)
                add("surface_cmd", {"t_ns": d["t_ns"], "defl": d["defl_cmd"]})
            elif topic == TP.SENSOR_IMU:
                add("imu", {"t_ns": d["t_ns"], "gyro": d["gyro_frd"], "f": d["specific_force_frd"]})
            elif topic == TP.SENSOR_VERTICAL_GYRO:
                add("vgyro", {"t_ns": d["t_ns"], "phi": d["phi"], "theta": d["theta"]})
            elif topic == TP.SENSOR_CABLE_ANGLE:
                add("cable_angle", {"t_ns": d["t_ns"], "phi_t": d["phi_t"], "theta_t": d["theta_t"]})
            elif topic == TP.CABLE_POINTS:
                pts = np.vstack([d["p_pos_ned"][None, :], d["node_pos_ned"][::-1]])
                cable.append((d["t_ns"], pts))
            elif topic == TP.AUTOPILOT_STATUS:
                for st in d["status"]:
                    vals = st["values"]
                    status.append((d["t_ns"], str(vals.get("mode", st["message"] or "?")),
                                   st["level"], vals))
                    break          # the first status of the array is the autopilot's
            elif topic == TP.AUTOPILOT_COMMAND:
                c = {"error": str(d)} if isinstance(d, Exception) else d
                commands.append((_log_ns / 1e9, c))
            elif topic == TP.DIAGNOSTICS:
                ndiag += 1
                for st in d["status"]:
                    if st["name"] == "tow_plant":      # its counters (verdict counters' fallback)
                        plant_diag.append((d["t_ns"] / 1e9, st["level"], st["message"], st["values"]))
    except Exception as exc:  # noqa: BLE001 - keep what was read; the report says why it stopped
        err = f"{type(exc).__name__}: {exc}"

    run = Run(bag=bag, summary=summary, custom_data=custom, counts=counts, read_error=err,
              schedule=schedule)
    run.target = _stack(rows.get("target", []), ("pos", "quat", "vel_frd", "omega"))
    if run.target is not None:
        run.target["euler"] = G.euler_321(run.target.quat)
    run.tug = _stack(rows.get("tug", []), ("pos", "quat"))
    if run.tug is not None:
        run.tug["psi"] = G.euler_321(run.tug.quat)[:, 2]
    run.accel = _stack(rows.get("accel", []), ("acc_ned",))
    for name in ("tension", "tension_vehicle", "sensor_tension"):
        s = _stack(rows.get(name, []), ("force",))
        if s is not None:
            s["mag"] = np.linalg.norm(s.force, axis=1)
        setattr(run, name, s)
    run.reel = _stack(rows.get("reel", []), ("length", "rate"))
    run.surfaces = _stack(rows.get("surfaces", []), ("defl",))
    run.surface_cmd = _stack(rows.get("surface_cmd", []), ("defl",))
    run.imu = _stack(rows.get("imu", []), ("gyro", "f"))
    run.vgyro = _stack(rows.get("vgyro", []), ("phi", "theta"))
    run.cable_angle = _stack(rows.get("cable_angle", []), ("phi_t", "theta_t"))
    if cable:
        cable.sort(key=lambda c: c[0])
        run.cable_t = np.array([c[0] for c in cable], dtype=np.int64) / 1e9
        run.cable_points = [c[1] for c in cable]
    if status:
        status.sort(key=lambda s: s[0])
        run.status = Series(t=np.array([s[0] for s in status], dtype=np.int64) / 1e9,
                            mode=np.array([s[1] for s in status], dtype=object),
                            level=np.array([s[2] for s in status], dtype=object),
                            values=[s[3] for s in status])
    run.commands = sorted(commands, key=lambda c: c[0])
    run.diagnostics_count = ndiag
    run.plant_diagnostics = sorted(plant_diag, key=lambda x: x[0])
    run.complete = bag_info.get("complete")
    run.truncated_error = bag_info.get("error")
    finish_run(run, label)
    return run


def finish_run(run: Run, label: str | None = None) -> Run:
    """Fill the derived fields (scenario name, label, specific force from accel) of a Run."""
    s = run.summary or {}
    run.scenario = str(s.get("scenario") or run.custom_data.get("scenario")
                       or os.path.basename(os.path.dirname(os.path.abspath(run.bag))) or "run")
    run.label = label or run.scenario
    if run.accel is not None and run.target is not None and "specific_force" not in run.accel:
        q = np.array([_interp_quat(run.target.t, run.target.quat, t) for t in run.accel.t])
        run.accel["specific_force"] = G.specific_force_body(run.accel.acc_ned, q)
    return run


def _interp_quat(t, Q, tq):
    """Nearest-sample quaternion (the truth topics share stamps, so this is exact there)."""
    k = int(np.clip(np.searchsorted(t, tq), 0, len(t) - 1))
    if k > 0 and abs(t[k - 1] - tq) < abs(t[k] - tq):
        k -= 1
    return Q[k]


# ------------------------------------------------------------------------ classification
_KIND_PATTERNS = {
    "roll": re.compile(r"roll|fig_?0?5\b|disturb|sensor_?offset|vg_?offset", re.I),
    "nz_step": re.compile(r"(?<![a-z])nz|normal_?acc|accel_?step|fig_?0?7\b|pitch_?step|g_?step", re.I),
    "maneuver": re.compile(r"case_?1|maneuv|manoeuv|stationkeep|station_keep|fig_?(0?9|10)\b", re.I),
    "retrieval": re.compile(r"case_?2|retriev|fig_?(11|12)\b|reel_?in", re.I),
}


def classify(run: Run) -> set:
    """Which of :data:`KINDS` apply to a run: from the scenario name (and summary 'kind'/'kinds'/
    'description'), then from the data (the reel shortening the cable by more than 20 %: retrieval;
    a maneuver command or mode (stationkeeping alone is not a maneuver), or, if nothing else
    applies and the cable is attached, Phi_T moving by more than 10 deg: maneuver; an
    nz command in the status that changes: nz_step)."""
    s = run.summary or {}
    kinds = set()
    declared = s.get("kinds") or s.get("kind")
    if isinstance(declared, str):
        declared = [declared]
    if isinstance(declared, (list, tuple)):
        kinds |= {k for k in declared if k in KINDS}
    text = " ".join(str(x) for x in (run.scenario, s.get("description", ""),
                                     run.custom_data.get("scenario", "")))
    for k, pat in _KIND_PATTERNS.items():
        if pat.search(text):
            kinds.add(k)
    if run.reel is not None and len(run.reel) > 1:
        L = run.reel.length
        if L[0] > 0 and L.min() < 0.8 * L[0]:
            kinds.add("retrieval")
    if any(isinstance(c, dict) and c.get("mode") == "maneuver" for _, c in run.commands):
        kinds.add("maneuver")
    if run.status is not None and any(m == "maneuver" for m in run.status.mode):
        kinds.add("maneuver")
    ca = (run.cable_angles() if not kinds and run.schedule.get("cable_attached", True)
          else None)
    if ca is not None and len(ca) > 1:
        ph = np.unwrap(ca.phi_t)
        if np.ptp(ph) > math.radians(10):
            kinds.add("maneuver")
    nz = run.nz_command()
    if nz is not None and len(nz) > 1 and np.ptp(nz.value) > 0:
        kinds.add("nz_step")
    return kinds


_SCAS_OFF = re.compile(r"scas_?off|no_?scas|without_?scas|uncontrolled|open_?loop", re.I)
_SCAS_ON = re.compile(r"scas_?on|with_?scas", re.I)


def scas_state(run: Run) -> str:
    """'on', 'off' or '?' for Fig. 11: summary 'scas' (bool or {roll,pitch,yaw}), the scenario
    name (scas_off / scas_on...), the operator's commands (scas flags, mode off), the status
    modes, and finally no autopilot status at all (fixed controls) = off."""
    s = run.summary or {}
    v = s.get("scas")
    if isinstance(v, dict):
        v = any(bool(x) for x in v.values())
    if isinstance(v, bool):
        return "on" if v else "off"
    if _SCAS_OFF.search(run.scenario):
        return "off"
    if _SCAS_ON.search(run.scenario):
        return "on"
    for _t, c in reversed(run.commands):
        if isinstance(c, dict) and "mode" in c:
            if c["mode"] == "off" or not any(c.get("scas", {}).values()):
                return "off"
            return "on"
    if run.status is not None and len(run.status):
        modes = set(run.status.mode)
        if modes <= {"off"}:
            return "off"
        flags = [v.get(f"scas_{ax}") for v in run.status["values"] for ax in ("pitch", "yaw")]
        flags = [f for f in flags if f is not None]
        if flags and all(str(f).lower() in ("off", "false", "0") for f in flags):
            return "off"
        return "on"
    if run.surface_cmd is not None:
        return "off"          # commands but no autopilot status: fixed/trim controls
    return "?"

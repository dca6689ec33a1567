"""Shared pieces of the tow_sim nodes (no physics here).

* the node runtime (parameters, executor, control lines, matching, flushing) is tow_runtime's
  (imported from there by every node: ``tow_runtime.node``, ``.process``, ``.timing``);
* :func:`load_cfg` loads the scenario named by the node's parameters with ``load_scenario``;
* :func:`stage_times` lists the plant's integration stage times of one control period (the tug
  node publishes the tow point at them; the plant cross-checks with the same function);
* :class:`WireTruth` / :func:`truth_from_messages`: the truth of one tick rebuilt from the
  plant's truth topics, for the sensor models (inverse of ``tow_sim.wire``: only the exact
  wire-axis maps of tow_msgs_py and the cable-angle geometry of ``Plant.outputs``, with the same
  core function ``tow_sim.core.cableangles.cable_angles``);
* ``*_cdr`` groups: the ``tow_sim.wire`` groups as CDR bytes (``Group.cdr``: the
  ``tow_msgs_py.fastcdr`` encoders, the same values as the wire.py builders, ~30x faster than
  building rclpy messages; publishers take bytes), as ``tow_sim.recording.Recorder`` writes them.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from tow_msgs_py import fastcdr as X
from tow_msgs_py import fastcdr_decode as D
from tow_runtime.node import Runtime
from tow_runtime.process import fail

from .. import wire as W
from ..core.types import TugState, cable_angles_ned


def load_cfg(rt: Runtime):
    from tow_runtime.config import ConfigError

    from ..core.config import load_scenario
    try:
        cfg = load_scenario(rt.p["scenario"], rt.overrides, getattr(rt, "fault_options", None))
    except ConfigError as exc:
        fail(f"config error: {exc}")
    except FileNotFoundError as exc:
        fail(str(exc))
    seed = int(rt.p["seed"])
    if seed >= 0:
        cfg = dataclasses.replace(cfg, seed=seed)
    return cfg


def network_cfg(cfg):
    from ..network_config import NetworkConfig
    return cfg.network if cfg.network is not None else NetworkConfig()


def n_ticks(cfg) -> int:
    return int(round(cfg.sim.duration_s * cfg.sim.control_rate_hz))


def substeps(cfg) -> int:
    return int(round(1.0 / (cfg.sim.plant_dt_s * cfg.sim.control_rate_hz)))


def plant_time(cfg, k: int) -> float:
    """t_k as the plant computes it (step_index * h, Plant.step): the float every node evaluates
    the analytic tug at, so their values equal the plant's bit for bit."""
    return (k * substeps(cfg)) * cfg.sim.plant_dt_s


def stage_times(cfg, k: int) -> list[tuple[int, float]]:
    """(t_ns, t) of the plant's derivative evaluations in [t_k, t_k+1] (RK4: every step start,
    midpoint and end; Euler: every step start and the period end), in order, without repeats
    (same float formulas as ``dynamics.integrate``; t_ns = convert.time_ns(t) = round(t * 1e9),
    inlined: t is a finite float here)."""
    h = cfg.sim.plant_dt_s
    nsub = substeps(cfg)
    t0 = plant_time(cfg, k)
    rk4 = cfg.sim.integrator == "rk4"
    out: list[tuple[int, float]] = []
    last = None
    for j in range(nsub):
        t = t0 + j * h
        for ts in ((t, t + 0.5 * h, t + h) if rk4 else (t, t + h)):
            ns = int(round(ts * 1e9))
            # the times are increasing: a repeat can only be the previous one (a step's end and
            # the next step's start)
            if ns != last:
                last = ns
                out.append((ns, ts))
    return out


def tug_samples(tug, cfg, k: int) -> list:
    """(t_ns, P position, velocity, acceleration NED as lists of 3 floats) at
    :func:`stage_times`, from the tug core."""
    out = []
    for ns, ts in stage_times(cfg, k):
        o = tug.raw(ts).tolist()
        out.append((ns, o[18:21], o[21:24], o[24:27]))
    return out


def trajectory_deviation(mine: list, received: list) -> tuple[bool, float]:
    """(same sample times, max |difference| of position/velocity/acceleration) between the
    plant's own tow point samples and the tug node's (both lists of (t_ns, p, v, a) NED; the
    vectors numpy arrays or sequences of floats)."""
    if len(mine) != len(received):
        return False, math.inf
    # fast path: the same times and the same values (== on floats; a NaN is never equal, so it
    # takes the general path below, whose max is then NaN: a mismatch, as before)
    if all(ns_a == ns_b and _fl(p_a) == _fl(p_b) and _fl(v_a) == _fl(v_b) and _fl(a_a) == _fl(a_b)
           for (ns_a, p_a, v_a, a_a), (ns_b, p_b, v_b, a_b) in zip(mine, received)):
        return True, 0.0
    dev = 0.0
    for (ns_a, p_a, v_a, a_a), (ns_b, p_b, v_b, a_b) in zip(mine, received):
        if ns_a != ns_b:
            return False, math.inf
        dev = max(dev, *(float(np.max(np.abs(np.asarray(x, float) - np.asarray(y, float))))
                         for x, y in ((p_a, p_b), (v_a, v_b), (a_a, a_b))))
    return True, dev


def same_trajectory_bytes(msg, t_ns: int, mine) -> bool:
    """True when ``msg`` (CDR bytes of /tug/tow_point_trajectory) is stamped ``t_ns`` and is,
    byte for byte, the plant's own samples ``mine()`` (a callable: evaluated only for the right
    stamp) encoded by ``fastcdr.tow_point_trajectory_cdr``, all finite.  Our tug node encodes
    with that encoder (canonical CDR), so equal values give equal bytes: the plant's cross-check
    without decoding ~1 kB and comparing 99 floats.  False: not known equal (take the decoding
    path, which says why)."""
    try:
        if D.decode_header_stamp_ns(msg) != t_ns:
            return False
    except Exception:  # noqa: BLE001 - not even a header
        return False
    samples = mine()
    if bytes(msg) != X.tow_point_trajectory_cdr(t_ns, samples):
        return False
    # NaN is equal to itself in bytes, not as a float: the sum of every value is finite iff
    # each is (a finite sum that overflows only sends the caller down the decoding path)
    s = 0.0
    for _ns, p, v, a in samples:
        s += p[0] + p[1] + p[2] + v[0] + v[1] + v[2] + a[0] + a[1] + a[2]
    return s - s == 0.0


def _fl(v) -> list:
    return v.tolist() if isinstance(v, np.ndarray) else list(v)


class WireTruth:
    """The plant truth of one tick as far as the contract topics carry it.

    Attributes are those of ``PlantOutputs`` that the truth topics determine; any other
    attribute (alpha, airspeed, aerodynamic forces, segment tensions, ...) raises
    AttributeError naming it, so a sensor model needing more than the contract fails loudly
    instead of reading a made-up value."""

    _MISSING = {f.name for f in dataclasses.fields(__import__("tow_sim.core.types", fromlist=["PlantOutputs"]).PlantOutputs)}

    def __init__(self, **kw):
        self.__dict__.update(kw)

    def __getattr__(self, name):
        if name in WireTruth._MISSING:
            raise AttributeError(f"PlantOutputs.{name} is not carried by the truth topics of the "
                                 f"contract; the sensors node cannot provide it")
        raise AttributeError(name)


def truth_from_messages(t: float, tug: TugState, odom: dict, accel: dict, tension: dict,
                        points: dict, reel: dict, surfaces: dict, attach_body_m, g: float) -> WireTruth:
    """Rebuild the truth of one tick from the parsed truth messages (tow_msgs_py parsers) and
    the tug state of the analytic tug core at the same time."""
    from ..core.plant import quat_to_euler, quat_to_matrix
    from ..core.types import specific_force
    q = np.asarray(odom["quat_ned_frd"], float)
    q = q / np.linalg.norm(q)
    R = quat_to_matrix(q)
    acc = np.asarray(accel["acc_ned"], float)
    nodes = np.asarray(points["node_pos_ned"], float)
    P = np.asarray(points["p_pos_ned"], float)
    n = nodes.shape[0]
    att = nodes[0] + R @ np.asarray(attach_body_m, float)
    # cable direction at the vehicle in tug-fixed axes: Plant.outputs' function (core.cableangles)
    upper = nodes[1] if n > 1 else P
    phi_t, theta_t = cable_angles_ned(att - upper, tug.quat)
    return WireTruth(
        t=t, tug=tug, veh_pos_ned=np.asarray(odom["pos_ned"], float),
        veh_vel_ned=np.asarray(odom["vel_ned"], float), veh_acc_ned=acc, veh_quat=q,
        veh_euler=quat_to_euler(q), veh_omega_body=np.asarray(odom["omega_frd"], float),
        veh_omega_dot_body=np.asarray(accel["omega_dot_frd"], float),
        specific_force_body=specific_force(R, acc, g),     # Plant.outputs' arithmetic
        node_pos_ned=nodes, attach_pos_ned=att,
        force_on_tug_ned=np.asarray(tension["force"], float),
        reel_length=float(reel["length_m"]), reel_rate=float(reel["rate_mps"]),
        surfaces=np.asarray(surfaces["defl"], float),
        cable_phi_t=phi_t, cable_theta_t=theta_t, n_masses=n)


# ----------------------------------------------------------------------------- CDR groups
# the tow_sim.wire groups as bytes (tow_msgs_py.fastcdr; the rows are written once, in wire.py)
tug_cdr = W.TUG.cdr                     # wire.tug_messages as bytes
plant_state_cdr = W.PLANT_STATE.cdr     # wire.plant_state_messages as bytes
sensor_cdr = W.SENSORS.cdr              # wire.sensor_messages as bytes


def cable_points_cdr(out, t_ns: int):
    """wire.cable_points_message as bytes."""
    return W.CABLE.cdr(out, t_ns)[0]

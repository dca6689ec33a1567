"""Replay regression: ``tow-sil replay BAG``: the bag's sensor topics, tick by tick in lockstep, to
a flight computer (our autopilot node or an external command), its new commands against the
recorded ones.

Open loop by design: the plant is not re-simulated.  Each tick k the replayer publishes the four
recorded sensor messages stamped t_k (their recorded CDR bytes, unchanged; a topic the bag lacks
at that tick, e.g. a dropout fault, is not published) and waits, as the lockstep plant does, for
the surface command stamped t_k (up to ``lockstep_timeout_s``, default 10 s or the scenario's
network.lockstep_timeout_s if longer; a tick without an answer is counted missing and the replay
goes on).  Operator commands recorded on /tow/autopilot/command
are republished (latched) before the first tick whose stamp is >= their log time.  A command that
differs from the recorded one does not change the later inputs: the differences measure the
flight computer, not a closed loop.

``--autopilot internal`` starts ``tow_autopilot_node`` with the parameters the launcher gives it
for the scenario of the bag (summary.json ``scenario_file``, ``overrides``, ``seed`` and
``fault_options``; or ``--scenario``), on a leased ROS domain; ``external`` starts ``--fc-cmd`` with that
domain's environment (``tow_msgs_py.dds.ros_env``).  Our autopilot replayed against its own
lockstep (or headless) bag reproduces its commands bit for bit (tests/test_network_replay.py).

Outputs in DIR: ``replay.mcap`` (the new commands on /tow/autopilot/surface_cmd and the recorded
ones on /tow/replay/recorded_surface_cmd, raw CDR), ``replay.json`` (per surface: max and RMS
difference, first tick beyond ``tol``), ``replay.png`` (recorded and new commands, difference),
``logs/``.
"""
from __future__ import annotations

import json
import math
import os
import queue
import signal
import subprocess
import sys
import time

import numpy as np

from tow_runtime import protocol as P
from tow_msgs_py import topics as TP

RECORDED_TOPIC = "/tow/replay/recorded_surface_cmd"
DEFAULT_TIMEOUT_S = 10.0        # wait per tick for the command (s), unless the scenario's is longer
SURFACES = TP.SURFACE_NAMES


class ReplayInputError(ValueError):
    """Bad input (exit 2): no sensor data, no recorded commands, no scenario for internal."""


def read_bag(bag: str) -> dict:
    """Sensor messages per tick (raw CDR), recorded commands, operator commands of a bag."""
    from tow_msgs_py import fastcdr_decode as D
    from tow_msgs_py.bag import read_raw

    sensors: dict[int, dict] = {}
    recorded: dict[int, tuple] = {}
    operator: list = []
    info: dict = {}
    bad_cmd = 0
    for topic, _ty, log_ns, _pub, data in read_raw(bag, info=info):
        if topic in TP.SENSOR_TOPICS:
            t_ns = D.decode_header_stamp_ns(data)
            sensors.setdefault(t_ns, {})[topic] = bytes(data)
        elif topic == TP.SURFACE_CMD:
            try:
                d = D.parse_surface_cmd(data)
            except ValueError:
                bad_cmd += 1
                continue
            recorded[d["t_ns"]] = (np.asarray(d["defl_cmd"], float), bytes(data))
        elif topic == TP.AUTOPILOT_COMMAND:
            operator.append((int(log_ns), bytes(data)))
    operator.sort(key=lambda x: x[0])
    return {"sensors": sensors, "recorded": recorded, "operator": operator, "complete": info.get("complete"),
            "read_error": info.get("error"), "malformed_recorded": bad_cmd}


def run_fault_options(summary: dict, scenario: str, overrides: list) -> list:
    """The ``--fault`` entries of the run of ``summary``: its ``fault_options``; for a summary
    without them (older runs), its ``faults`` rows that are not in the scenario file."""
    if "fault_options" in summary:
        return list(summary["fault_options"] or [])
    from tow_sim.core.config import load_scenario
    own = {f.id for f in load_scenario(scenario, overrides).faults}
    out = []
    for row in summary.get("faults") or []:
        if not isinstance(row, dict) or row.get("id") in own:
            continue
        keys = {"id": row["id"], "target": row["target"], "kind": row["kind"], "start_s": row["start_s"],
                **({"end_s": row["end_s"]} if row.get("end_s") is not None else {}), **(row.get("parameters") or {})}
        out.append(",".join(f"{k}={json.dumps(v)}" for k, v in keys.items()))
    return out


def _autopilot_params(cfg, scenario: str, overrides: list, faults: list, seed: int, out_dir: str,
                      n_ticks: int, expect: dict) -> dict:
    """The parameters the launcher gives tow_autopilot_node for this scenario (launch.py)."""
    from .launch import dropout_windows, trim_json_parameter
    from .network_config import NetworkConfig
    net = cfg.network or NetworkConfig()
    rate = cfg.sim.control_rate_hz
    return {"scenario": os.path.abspath(scenario), "overrides_json": json.dumps(list(overrides)), "seed": seed,
            "mode": "lockstep", "control": "stdio", "executor": net.executor, "out_dir": out_dir,
            "lockstep_timeout_s": net.lockstep_timeout_s, "startup_timeout_s": net.startup_timeout_s,
            "diagnostics_rate_hz": net.diagnostics_rate_hz, "use_sim_time": False,
            "faults_json": json.dumps(list(faults)), "expect_json": json.dumps(expect),
            "control_rate_hz": rate, "n_ticks": int(n_ticks), "controls_mode": cfg.controls.mode,
            "fixed_cmd_json": json.dumps([float(x) for x in cfg.controls.fixed_rad]),
            "trim_json": trim_json_parameter(cfg) if cfg.controls.mode in ("trim", "autopilot") else "",
            "sensors": cfg.sensors is not None, "status_rate_hz": net.status_rate_hz,
            "dropouts_json": json.dumps(dropout_windows(cfg))}


def replay(bag: str, out_dir: str, autopilot: str = "internal", fc_cmd: str | None = None,
           tol_rad: float = 0.0, scenario: str | None = None, overrides: list | None = None,
           lockstep_timeout_s: float | None = None, startup_timeout_s: float = 60.0,
           progress=None) -> dict:
    """Replay ``bag`` (see module doc); returns the replay.json dict."""
    from tow_msgs_py import dds
    from tow_msgs_py import fastcdr_decode as D

    data = read_bag(bag)
    ticks = sorted(data["sensors"])
    if not ticks:
        raise ReplayInputError(f"{bag}: no sensor messages ({', '.join(TP.SENSOR_TOPICS)}) to replay")
    if not data["recorded"]:
        raise ReplayInputError(f"{bag}: no recorded {TP.SURFACE_CMD} to compare with")
    summary = {}
    sp = os.path.join(os.path.dirname(os.path.abspath(bag)), "summary.json")
    if os.path.isfile(sp):
        with open(sp, encoding="utf-8") as fh:
            summary = json.load(fh)
    cfg = None
    if autopilot == "internal":
        from tow_sim.core.config import load_scenario
        scen = scenario or summary.get("scenario_file")
        if scen and not os.path.isabs(scen) and not os.path.isfile(scen):
            cand = os.path.join(os.path.dirname(os.path.abspath(bag)), scen)
            scen = cand if os.path.isfile(cand) else scen
        if not scen or not os.path.isfile(scen):
            raise ReplayInputError(f"{bag}: --autopilot internal needs the run's scenario: no summary.json naming "
                                   f"a scenario file that exists next to the bag; give --scenario FILE")
        overrides = list(summary.get("overrides") or []) if overrides is None and not scenario else list(overrides or [])
        # the run's --fault entries describe the recorded data (e.g. a sensor dropout): kept with --scenario too
        faults = run_fault_options(summary, scen, overrides)
        cfg = load_scenario(scen, overrides, faults)
        seed = int(summary.get("seed", cfg.seed))
        if cfg.controls.mode == "autopilot" and cfg.sensors is None:
            raise ReplayInputError(f"{scen}: controls.mode=autopilot without a sensors section: nothing to replay")
    rate = cfg.sim.control_rate_hz if cfg is not None else float(summary.get("control_rate_hz") or 100.0)
    if lockstep_timeout_s is None:
        # not the plant's 2 s: a replay measures the answers, not deadlines (tow-sil run --mode
        # realtime does), and on a loaded machine a DDS sample lost and resent can take longer
        lockstep_timeout_s = max(DEFAULT_TIMEOUT_S, cfg.network.lockstep_timeout_s
                                 if cfg is not None and cfg.network is not None else 0.0)
    os.makedirs(os.path.join(out_dir, "logs"), exist_ok=True)

    lease = dds.allocate_domain_id()
    env = dds.ros_env(lease.domain_id)
    env.setdefault("NUMBA_CACHE_DIR", os.environ.get("NUMBA_CACHE_DIR", os.path.join(sys.prefix, "numba_cache")))
    env["PYTHONUNBUFFERED"] = "1"
    saved_env = {k: os.environ.get(k) for k in env}
    os.environ.update(env)                   # this process's participant: the same domain and profile
    for k in set(saved_env) - set(env):
        os.environ.pop(k, None)

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from tow_msgs_py import qos as Q

    node_proc = fc = fc_log = None
    events: queue.Queue = queue.Queue()
    new: dict[int, tuple] = {}
    late = {"n": 0}
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=lease.domain_id)
    node = rclpy.create_node("tow_replay", context=ctx)
    exe = SingleThreadedExecutor(context=ctx)
    exe.add_node(node)
    try:
        pubs = {t: node.create_publisher(TP.topic(t).msg_class, t, Q.profile(TP.topic(t).qos))
                for t in TP.SENSOR_TOPICS}
        op_pub = (node.create_publisher(TP.topic(TP.AUTOPILOT_COMMAND).msg_class, TP.AUTOPILOT_COMMAND,
                                        Q.profile(TP.topic(TP.AUTOPILOT_COMMAND).qos)) if data["operator"] else None)
        state = {"want": None}

        def on_cmd(msg):
            try:
                d = D.parse_surface_cmd(msg)
            except ValueError:
                return                          # malformed: the tick stays unanswered (counted missing)
            if d["t_ns"] in new:
                return                          # one answer per tick: the first
            if state["want"] is not None and d["t_ns"] < state["want"]:
                late["n"] += 1
            new[d["t_ns"]] = (np.asarray(d["defl_cmd"], float), bytes(msg))

        node.create_subscription(TP.topic(TP.SURFACE_CMD).msg_class, TP.SURFACE_CMD, on_cmd,
                                 Q.profile(TP.topic(TP.SURFACE_CMD).qos), raw=True)

        # ---- the flight computer
        if autopilot == "internal":
            from .launch import NodeProc
            expect = {"pub": {TP.SURFACE_CMD: 1},
                      "sub": {**{t: 1 for t in TP.SENSOR_TOPICS}, **({TP.AUTOPILOT_COMMAND: 1} if op_pub else {})}}
            pfile = os.path.join(out_dir, "logs", "autopilot.params.yaml")
            from .launch import write_params
            write_params(pfile, _autopilot_params(cfg, scen, overrides, faults, seed, os.path.abspath(out_dir),
                                                   len(ticks), expect))
            node_proc = NodeProc("autopilot", pfile, os.path.join(out_dir, "logs", "autopilot.log"), env, events)
        else:
            fc_log = open(os.path.join(out_dir, "logs", "fc.log"), "w", encoding="utf-8")
            fc = subprocess.Popen(fc_cmd, shell=True, env=env, stdout=fc_log, stderr=subprocess.STDOUT,
                                  start_new_session=True)

        def spin_until(pred, timeout):
            end = time.monotonic() + timeout
            while not pred():
                if time.monotonic() > end:
                    return False
                exe.spin_once(timeout_sec=0.005)
            return True

        def fc_dead():
            if node_proc is not None:
                return node_proc.poll() is not None
            return fc.poll() is not None

        # ---- matching (and 'ready' of our node), then go
        def matched():
            return (all(p.get_subscription_count() >= 1 for p in pubs.values())
                    and node.count_publishers(TP.SURFACE_CMD) >= 1)
        ready = {"ok": node_proc is None}

        def pump():
            try:
                while True:
                    _role, ev = events.get_nowait()
                    if isinstance(ev, P.Ready):
                        ready["ok"] = True
            except queue.Empty:
                pass
            return ready["ok"] and matched()
        if not spin_until(lambda: pump() or fc_dead(), startup_timeout_s) or fc_dead():
            who = "tow_autopilot_node" if node_proc is not None else f"the flight computer ({fc_cmd})"
            raise RuntimeError(f"{who} did not match the replayer within {startup_timeout_s} s "
                               f"(ROS_DOMAIN_ID={lease.domain_id}); see {os.path.join(out_dir, 'logs')}")
        if node_proc is not None:
            node_proc.send(P.GO)
        spin_until(lambda: False, 0.05)          # let the last discovery traffic settle

        # ---- lockstep feeding
        op = list(data["operator"])
        missing = []
        t0 = time.perf_counter()
        last_print = t0
        for i, t_ns in enumerate(ticks):
            while op and op[0][0] <= t_ns:
                op_pub.publish(op.pop(0)[1])
            state["want"] = t_ns
            for topic in TP.SENSOR_TOPICS:
                raw = data["sensors"][t_ns].get(topic)
                if raw is not None:
                    pubs[topic].publish(raw)
            if not spin_until(lambda: t_ns in new or fc_dead(), lockstep_timeout_s):
                missing.append(t_ns)
            elif t_ns not in new:
                missing.extend(ticks[i:])
                break                            # the flight computer died
            if progress and time.perf_counter() - last_print > 1.0:
                last_print = time.perf_counter()
                progress(i + 1, len(ticks))
        loop_s = time.perf_counter() - t0
        spin_until(lambda: False, 0.05)
    finally:
        if node_proc is not None:
            node_proc.stop(timeout=5.0)
        if fc is not None:
            if fc.poll() is None:
                try:
                    os.killpg(fc.pid, signal.SIGTERM)
                except ProcessLookupError:
                    pass
                try:
                    fc.wait(timeout=5.0)
                except subprocess.TimeoutExpired:
                    os.killpg(fc.pid, signal.SIGKILL)
                    fc.wait(timeout=5.0)
            fc_log.close()
        try:
            exe.shutdown()
            node.destroy_node()
            rclpy.shutdown(context=ctx)
        except Exception:  # noqa: BLE001 - shutting down
            pass
        lease.release()
        for k, v in saved_env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return _compare(bag, out_dir, data, ticks, new, missing, tol_rad, rate,
                    {"autopilot": autopilot, "fc_cmd": fc_cmd, "domain_id": lease.domain_id,
                     "loop_wall_s": loop_s, "late_answers": late["n"],
                     "fc_exit_code": (node_proc.exit_code if node_proc is not None else fc.returncode)})


def _compare(bag, out_dir, data, ticks, new, missing, tol, rate, meta) -> dict:
    from tow_msgs_py.bag import BagWriter

    both = [t for t in ticks if t in new and t in data["recorded"]]
    rec = np.array([data["recorded"][t][0] for t in both]).reshape(-1, 3)
    got = np.array([new[t][0] for t in both]).reshape(-1, 3)
    diff = got - rec
    tt = np.array(both, dtype=np.int64)
    surfaces = {}
    ok = not missing and len(both) > 0
    for j, name in enumerate(SURFACES):
        e = np.abs(diff[:, j]) if len(both) else np.zeros(0)
        beyond = np.nonzero(e > tol)[0]
        surfaces[name] = {
            "max_abs_diff_rad": float(e.max()) if e.size else None,
            "rms_diff_rad": float(math.sqrt(float(np.mean(e * e)))) if e.size else None,
            "n_beyond_tol": int(beyond.size),
            "first_tick_beyond_tol": int(round(tt[beyond[0]] * rate / 1e9)) if beyond.size else None,
            "first_time_beyond_tol_s": float(tt[beyond[0]] / 1e9) if beyond.size else None,
            "bit_identical": bool(e.size and np.array_equal(got[:, j], rec[:, j])),
        }
        ok &= beyond.size == 0
    no_recorded = [t for t in ticks if t in new and t not in data["recorded"]]
    out = {"bag": os.path.abspath(bag), "open_loop": True,
           "note": "open loop: the recorded sensor data drive the flight computer; the plant is not "
                   "re-simulated, so a differing command does not change the later inputs",
           **meta, "tol_rad": tol, "ticks": len(ticks), "answered": len(new), "compared": len(both),
           "missing_answers": len(missing),
           "first_missing_s": (missing[0] / 1e9) if missing else None,
           "ticks_without_recorded_command": len(no_recorded), "bag_complete": data["complete"],
           "surfaces": surfaces, "ok": bool(ok)}
    with BagWriter(os.path.join(out_dir, "replay.mcap"), custom_data={"replay_of": os.path.abspath(bag)}) as w:
        w.add_topic(TP.SURFACE_CMD, TP.topic(TP.SURFACE_CMD).type)
        w.add_topic(RECORDED_TOPIC, TP.topic(TP.SURFACE_CMD).type)
        for t in ticks:
            if t in data["recorded"]:
                w.write_raw(RECORDED_TOPIC, data["recorded"][t][1], t)
            if t in new:
                w.write_raw(TP.SURFACE_CMD, new[t][1], t)
    with open(os.path.join(out_dir, "replay.json"), "w", encoding="utf-8") as fh:
        json.dump(out, fh, indent=2)
    try:
        _plot(os.path.join(out_dir, "replay.png"), tt / 1e9, rec, got, tol)
        out["plot"] = os.path.join(out_dir, "replay.png")
    except Exception as exc:  # noqa: BLE001 - the numbers are the result; the plot is a view of them
        out["plot_error"] = f"{type(exc).__name__}: {exc}"
    with open(os.path.join(out_dir, "replay.json"), "w", encoding="utf-8") as fh:
        json.dump(out, fh, indent=2)
    return out


def _plot(path, t, rec, got, tol):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=(10, 7.5), dpi=100)
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, 2, sharex=True, gridspec_kw={"width_ratios": [2, 1]})
    for j, name in enumerate(SURFACES):
        a, b = axes[j]
        a.plot(t, np.degrees(rec[:, j]), lw=2.0, color="0.6", label="recorded")
        a.plot(t, np.degrees(got[:, j]), lw=1.0, color="C0", ls="--", label="replayed")
        a.set_ylabel(f"{name} cmd [deg]")
        b.plot(t, np.degrees(got[:, j] - rec[:, j]), color="C3", lw=1.0)
        if tol > 0:
            for s in (-1, 1):
                b.axhline(s * math.degrees(tol), color="k", ls=":", lw=0.8)
        b.set_ylabel("replayed - recorded [deg]")
    axes[0][0].legend(loc="best", fontsize=8)
    axes[0][0].set_title("open-loop replay: commands for the recorded sensor data")
    axes[-1][0].set_xlabel("t [s]")
    axes[-1][1].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(path)


def format_table(res: dict) -> str:
    rows = [("surface", "max |diff| [rad]", "rms [rad]", "beyond tol", "first beyond [s]", "bit-identical")]
    for name, s in res["surfaces"].items():
        rows.append((name, "-" if s["max_abs_diff_rad"] is None else f"{s['max_abs_diff_rad']:.3e}",
                     "-" if s["rms_diff_rad"] is None else f"{s['rms_diff_rad']:.3e}", str(s["n_beyond_tol"]),
                     "-" if s["first_time_beyond_tol_s"] is None else f"{s['first_time_beyond_tol_s']:.3f}",
                     "yes" if s["bit_identical"] else "no"))
    w = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(w[i]) for i, c in enumerate(r)).rstrip() for r in rows]
    lines.insert(1, "  ".join("-" * x for x in w))
    return "\n".join(lines)

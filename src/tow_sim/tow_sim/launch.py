"""Launcher of the SIL node network: ``run_network(cfg, args) -> summary dict``.

Called by ``tow-sil run SCENARIO --mode lockstep|realtime``.  Every node is its own process
(``tow_<role>_node --ros-args --params-file DIR/params/<role>.yaml``) started with the
environment of ``tow_msgs_py.dds.ros_env(domain_id, network=args.network)`` on a domain leased
from ``tow_msgs_py.dds.allocate_domain_id()`` (unless ``--domain-id``).  Sequence:

  1. validate; compute what the headless runner derives from the plant and the autopilot node
     cannot (it may not import tow_sim): the initial trim -> parameter ``trim_json``;
  2. start recorder, plant, tug, sensors (if the scenario has a sensors section) and autopilot
     (unless ``--autopilot external``); each waits until its publishers and subscriptions have
     the matches the launcher computed (``expect_json``: the recorder and every consumer), then
     reports ``ready`` (control lines ``@towsil {...}`` on its stdout, which also goes to
     DIR/logs/<node>.log);
  3. ``go`` to every node (on stdin); the plant runs tick 0 .. N;
  4. at the end every node flushes (waits until its readers acknowledged everything) and reports
     ``done`` with its publication counts; the launcher sends their sum to the recorder
     (``expect``), which closes the bag once it holds them (or after network.end_timeout_s);
  5. DIR/summary.json.
A node that dies ends the run: the others are stopped, the bag closed, the node and its last
log lines named, ok=false.  Ctrl-C (SIGINT/SIGTERM to the launcher) stops the run cleanly with a
readable bag.  Nodes run in their own sessions (a terminal's Ctrl-C reaches only the launcher,
which stops them in order) and get SIGTERM if the launcher dies (PR_SET_PDEATHSIG), and stdin
closing also stops them.
"""
from __future__ import annotations

import ctypes
import dataclasses
import json
import os
import queue
import shutil
import signal
import subprocess
import sys
import threading
import time

import numpy as np

from tow_msgs_py import topics as TP

from .network_config import NetworkConfig
from .runsummary import PHYSICS_KEYS, command_summary
from tow_runtime import process as PR
from tow_runtime import protocol as P

ROLES = ("recorder", "plant", "tug", "sensors", "autopilot")
_EXE = {"recorder": "tow_recorder_node", "plant": "tow_plant_node", "tug": "tow_tug_node",
        "sensors": "tow_sensors_node", "autopilot": "tow_autopilot_node", "bench": "tow_bench_node"}
_MOD = {"recorder": "tow_sim.nodes.recorder_node", "plant": "tow_sim.nodes.plant_node",
        "tug": "tow_sim.nodes.tug_node", "sensors": "tow_sim.nodes.sensors_node",
        "autopilot": "tow_autopilot.nodes.autopilot_node", "bench": "tow_sim.nodes.bench_node"}
#: network.composition bench: the roles the one bench process holds (tow_bench_node), in the
#: order a failure is attributed to them
BENCH_ROLES = ("plant", "tug", "sensors", "recorder")


class NetworkError(RuntimeError):
    pass


# --------------------------------------------------------------------------- topology
def topology(sensors: bool, autopilot_internal: bool, faults: bool = False) -> dict:
    """{role: {"pub": [topics], "sub": [topics]}} of the network's nodes (explicit entities only;
    the /clock subscription rclpy makes for use_sim_time is not counted), from the contract's
    tables (``tow_msgs_py.topics.published_by`` / ``subscribed_by``).  ``faults``: the
    scenario has a fault schedule (the plant publishes /tow/faults)."""
    roles = ["plant", "tug", "recorder"] + (["sensors"] if sensors else []) \
        + (["autopilot"] if autopilot_internal else [])
    return {r: {"pub": list(TP.published_by(r, faults=faults)),
                "sub": list(TP.subscribed_by(r, sensors=sensors))} for r in roles}


#: topics our nodes publish with rclpy-built messages (no tow_msgs_py.fastcdr encoder)
RCLPY_BUILT: tuple = ()


def canonical_topics(topo: dict) -> list:
    """Topics whose every publisher in the run encodes canonical CDR (tow_msgs_py.fastcdr):
    the recorder stores their bytes as they are.  Topics an outsider may also publish (the
    flight computer's, the operator command, /diagnostics with an external flight computer)
    are not in it."""
    ours = {t for role, ent in topo.items() if role != "recorder" for t in ent["pub"]}
    if "autopilot" not in topo:
        ours.discard(TP.DIAGNOSTICS)
    return sorted(ours - set(RCLPY_BUILT))


def expectations(topo: dict, external_fc: bool, sensors: bool, use_sim_time: bool = False) -> dict:
    """Per role, the matches to wait for: {"pub": {topic: #subscriptions}, "sub": {topic:
    #publishers}} (lower bounds; an external flight computer counts as one reader of the sensor
    topics, or of /clock without sensors, and one writer of the surface command).

    ``use_sim_time``: every node of ours then also has rclpy's own /clock reader (its
    TimeSource), and a publisher's match count cannot tell those from the explicit ones.  They
    are added to the /clock writer's count; without them the plant could start as soon as three
    TimeSource readers had matched, before the writer knew the tug's or the trim-mode autopilot's
    /clock reader, and tick 0 (VOLATILE) would never reach that reader: the lockstep run then
    waited at tick 0 (seen once in CI, test_sigint_stops_cleanly_with_a_readable_bag)."""
    subs: dict[str, int] = {}
    pubs: dict[str, int] = {}
    for ent in topo.values():
        for x in ent["sub"]:
            subs[x] = subs.get(x, 0) + 1
        for x in ent["pub"]:
            pubs[x] = pubs.get(x, 0) + 1
    if use_sim_time:
        subs[TP.CLOCK] = subs.get(TP.CLOCK, 0) + len(topo)
    if external_fc:
        for x in (TP.SENSOR_TOPICS if sensors else (TP.CLOCK,)):
            subs[x] = subs.get(x, 0) + 1
        pubs[TP.SURFACE_CMD] = pubs.get(TP.SURFACE_CMD, 0) + 1
    out = {}
    for role, ent in topo.items():
        out[role] = {"pub": {x: subs.get(x, 0) for x in ent["pub"] if subs.get(x, 0) > 0},
                     "sub": {x: pubs.get(x, 0) for x in ent["sub"] if pubs.get(x, 0) > 0}}
    return out


def published_rates(cfg, sensors: bool) -> dict:
    """Rate (Hz) at which each contract topic is published in a network run (see docs/network.md)."""
    f = cfg.sim.control_rate_hz
    net = cfg.network or NetworkConfig()

    def dec(r):
        return f / max(1, int(round(f / r)))
    state = f if sensors else dec(cfg.record.state_rate_hz)
    cable = f if sensors else dec(cfg.record.cable_rate_hz)
    rates = {TP.CLOCK: f, TP.TUG_ODOM: dec(cfg.record.state_rate_hz), TP.TUG_TRAJECTORY: f,
             TP.TARGET_ODOM: state, TP.TARGET_ACCEL: state, TP.CABLE_TENSION: state,
             TP.REEL_STATE: state, TP.TARGET_SURFACES: state, TP.CABLE_POINTS: cable,
             TP.SCENE: dec(net.scene_rate_hz), TP.SURFACE_CMD: f}
    if sensors:
        rates.update({t: f for t in TP.SENSOR_TOPICS})
    if cfg.controls.mode == "autopilot":
        rates[TP.AUTOPILOT_STATUS] = dec(net.status_rate_hz)
    return rates


# --------------------------------------------------------------------------- processes
def _preexec(rt_priority: int = 0, launcher_pid: int = 0):
    """In the child: its own session, SIGTERM when the launcher dies; with ``rt_priority`` > 0
    SCHED_FIFO at that priority (inherited by every thread the node creates: the DDS receive
    threads too), else nice -10, else unchanged (the launcher reads back what took effect)."""
    os.setsid()
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGTERM)          # PR_SET_PDEATHSIG
    except OSError:
        pass
    if launcher_pid and os.getppid() != launcher_pid:
        os._exit(1)        # the launcher died before PDEATHSIG was set: it would never come
    if rt_priority > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(rt_priority))
        except OSError:
            try:
                os.nice(-10)
            except OSError:
                pass


#: realtime mode: the nodes of the tick chain get the real-time priority (not the recorder,
#: which real time does not wait for)
RT_ROLES = ("plant", "tug", "sensors", "autopilot")


def scheduling_of(pid: int) -> dict:
    """{"policy": "fifo"|"rr"|"other"|..., "priority": n, "nice": n} of a process."""
    names = {os.SCHED_OTHER: "other", os.SCHED_FIFO: "fifo", os.SCHED_RR: "rr",
             getattr(os, "SCHED_BATCH", -1): "batch", getattr(os, "SCHED_IDLE", -2): "idle"}
    try:
        pol = os.sched_getscheduler(pid)
        return {"policy": names.get(pol, str(pol)),
                "priority": os.sched_getparam(pid).sched_priority,
                "nice": os.getpriority(os.PRIO_PROCESS, pid)}
    except OSError as exc:
        return {"policy": "unknown", "error": str(exc)}


def _command(role: str) -> list[str]:
    exe = os.path.join(os.path.dirname(sys.executable), _EXE[role])
    if os.path.isfile(exe) and os.access(exe, os.X_OK):
        return [exe]
    found = shutil.which(_EXE[role])
    return [found] if found else [sys.executable, "-m", _MOD[role]]


class NodeProc:
    """One node process: stdout+stderr to DIR/logs/<name>.log, control lines to a queue as
    (role, event).  ``roles``: the nodes it holds (a composed process: several; the role of a
    line is its ``node``)."""

    def __init__(self, role: str, params_file: str, log_path: str, env: dict, events: queue.Queue,
                 rt_priority: int = 0, roles=None):
        self.role = role
        self.name = role
        self.roles = list(roles or [role])
        self.composed = roles is not None
        self._role_of = {P.NAMES.get(r, r): r for r in self.roles}
        self.log_path = log_path
        self.events = events
        self.done = None
        self.ready = False
        self.error = None
        self.unmatched = None     # {"sub /topic": "0/1"}: why it gave up at start-up
        self.planned_kill = None         # the 'fault_kill' line of a scheduled node.<name> kill
        self.exit_code = None
        self.signalled: set = set()      # signals the launcher itself sent (shutdown)
        self._log = open(log_path, "w", buffering=1, encoding="utf-8")
        launcher = os.getpid()
        self.proc = subprocess.Popen(_command(role) + (self.roles if self.composed else [])
                                     + ["--ros-args", "--params-file", params_file],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, env=env,
                                     preexec_fn=lambda: _preexec(rt_priority, launcher),
                                     text=True, bufsize=1)
        self._reader = threading.Thread(target=self._read, name=f"log-{role}", daemon=True)
        self._reader.start()

    @property
    def pid(self) -> int:
        return self.proc.pid

    def stopped_by_signal(self) -> int | None:
        """The signal that stopped this node before it reported 'done' (its 'done' says so),
        unless the launcher sent it itself; else None."""
        sig = self.done.signal if self.done is not None else None
        if sig is None or int(sig) in self.signalled:
            return None
        return int(sig)

    def _read(self):
        for line in self.proc.stdout:
            self._log.write(line)
            try:
                ev = P.parse_line(line)
            except P.ProtocolError as exc:
                self._log.write(f"tow-sil launcher: bad control line ({exc})\n")
                continue
            if ev is not None:
                self.events.put((self._role_of.get(ev.node, self.roles[0]), ev))
        self._log.flush()
        self.events.put((self.roles[0], None))      # end of its output

    def send(self, line: str) -> None:
        if self.proc.stdin is None or self.proc.stdin.closed:
            return
        try:
            self.proc.stdin.write(line + "\n")
            self.proc.stdin.flush()
        except (BrokenPipeError, OSError, ValueError):
            pass

    def signal(self, sig) -> None:
        if self.proc.poll() is None:
            self.signalled.add(int(sig))
            try:
                self.proc.send_signal(sig)
            except ProcessLookupError:
                pass

    def poll(self):
        rc = self.proc.poll()
        if rc is not None:
            self.exit_code = rc
        return rc

    def wait(self, timeout: float) -> int | None:
        try:
            self.exit_code = self.proc.wait(timeout=max(0.0, timeout))
        except subprocess.TimeoutExpired:
            return None
        return self.exit_code

    def stop(self, timeout: float = 5.0) -> int | None:
        """'stop' and 'exit' on stdin, then SIGINT, then SIGKILL."""
        if self.poll() is not None:
            return self.exit_code
        self.send(P.STOP)
        self.send(P.EXIT)
        if self.wait(timeout) is not None:
            return self.exit_code
        self.signal(signal.SIGINT)
        if self.wait(timeout) is not None:
            return self.exit_code
        self.signal(signal.SIGKILL)
        return self.wait(5.0)

    def stop_node(self, timeout: float = 5.0):
        return self.stop(timeout)

    def close(self):
        try:
            self.proc.stdin.close()
        except OSError:
            pass
        self._reader.join(timeout=2.0)
        try:
            self._log.close()
        except OSError:
            pass

    def tail(self, n: int = 15) -> list[str]:
        try:
            if not self._log.closed:
                self._log.flush()
            with open(self.log_path, encoding="utf-8", errors="replace") as fh:
                return [ln.rstrip("\n") for ln in fh.readlines()[-n:]]
        except OSError:
            return []


class RoleProc:
    """One node of a composed process (network.composition: bench): its own control-line state
    (ready, done, error, planned kill) over the process it shares (pid, exit code, log, signals,
    stdin).  ``stop`` to it is addressed (``stop tow_tug``): the other nodes of the process go on."""

    def __init__(self, role: str, proc: NodeProc):
        self.role = role
        self.proc = proc
        self.done = None
        self.ready = False
        self.error = None
        self.unmatched = None
        self.planned_kill = None

    pid = property(lambda self: self.proc.pid)
    log_path = property(lambda self: self.proc.log_path)
    exit_code = property(lambda self: self.proc.exit_code)
    signalled = property(lambda self: self.proc.signalled)

    def stopped_by_signal(self) -> int | None:
        sig = self.done.signal if self.done is not None else None
        if sig is None or int(sig) in self.proc.signalled:
            return None
        return int(sig)

    def send(self, line: str) -> None:
        if line == P.STOP:
            line = P.stop_line([P.NAMES[self.role]])
        self.proc.send(line)

    def stop_node(self, timeout: float = 5.0):
        """Stop this node only (the process keeps the others)."""
        self.send(P.STOP)

    def stop(self, timeout: float = 5.0):
        return self.proc.stop(timeout)

    def poll(self):
        return self.proc.poll()

    def wait(self, timeout: float):
        return self.proc.wait(timeout)

    def signal(self, sig) -> None:
        self.proc.signal(sig)

    def close(self):
        self.proc.close()

    def tail(self, n: int = 15) -> list[str]:
        return self.proc.tail(n)


def _proc_of(p) -> NodeProc:
    """The process of a node (a RoleProc's shared process, or the NodeProc itself)."""
    return p.proc if isinstance(p, RoleProc) else p


def _describe(p) -> str:
    """'node plant (pid N)' or, in a composed process, 'process bench (pid N; nodes plant, tug,
    sensors, recorder), node plant'."""
    proc = _proc_of(p)
    if proc.composed:
        return (f"process {proc.name} (pid {proc.pid}; nodes {', '.join(proc.roles)}), "
                f"node {p.role}")
    return f"node {p.role} (pid {p.pid})"


# --------------------------------------------------------------------------- shared memory
SHM_DIR = "/dev/shm"
SHM_PREFIX = "fastrtps_"


def shm_files_of(pid: int) -> set:
    """Names (in /dev/shm) of the Fast DDS shared-memory files process ``pid`` maps or holds
    open: its segments ``fastrtps_<id>``, the port queues ``fastrtps_port<n>`` it listens on or
    writes to, and their ``_el`` lock files."""
    out = set()
    pre = os.path.join(SHM_DIR, SHM_PREFIX)
    try:
        with open(f"/proc/{pid}/maps", encoding="utf-8", errors="replace") as fh:
            for ln in fh:
                i = ln.find(pre)
                if i >= 0:
                    out.add(os.path.basename(ln[i:].split()[0]))
    except OSError:
        pass
    try:
        for fd in os.listdir(f"/proc/{pid}/fd"):
            try:
                link = os.readlink(f"/proc/{pid}/fd/{fd}")
            except OSError:
                continue
            if link.startswith(pre):
                out.add(os.path.basename(link))
    except OSError:
        pass
    return out


def remove_zombie_shm(names) -> list:
    """Remove the Fast DDS shared-memory files among ``names`` that no living process owns.

    A Fast DDS segment or port ``F`` is owned while its creator holds ``flock(F_el)`` (Fast DDS
    RobustExclusiveLock, which also re-checks after locking that a clean-up did not remove the
    file meanwhile): we take that lock ourselves (LOCK_NB), and only then remove ``F``, ``F_el``
    and the port's named semaphore ``sem.F_mutex``.  The nodes leave with os._exit (no DDS
    release: it can deadlock), so nothing else removes them; about 33 files (3 MB) per run
    accumulated otherwise.  Returns the removed names."""
    import fcntl
    removed = []
    bases = {n[:-3] if n.endswith("_el") else n for n in names if n.startswith(SHM_PREFIX)}
    for base in sorted(bases):
        el = os.path.join(SHM_DIR, base + "_el")
        try:
            fd = os.open(el, os.O_RDONLY)
        except OSError:
            continue                 # no lock file: not a Fast DDS object we can judge
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                continue             # owned by a living process
            for name in (base, "sem." + base + "_mutex", base + "_el"):
                try:
                    os.remove(os.path.join(SHM_DIR, name))
                    removed.append(name)
                except FileNotFoundError:
                    pass
                except OSError:
                    pass
        finally:
            os.close(fd)
    return removed


def remove_stale_shm(min_age_s: float = 10.0) -> tuple[list, int]:
    """Sweep /dev/shm: remove every Fast DDS shared-memory object no living process owns
    (:func:`remove_zombie_shm`'s test, the one of Fast DDS's own ``fastdds shm clean``) whose
    lock file is at least ``min_age_s`` old.  Those are what processes that died without
    releasing DDS left behind, whichever they were: the nodes of a launcher that was SIGKILLed
    (its own clean-up never ran), a killed test or tool process, any rclpy program of the
    machine that ended with ``os._exit``.  Each segment is ~0.6 MB of RAM (/dev/shm is tmpfs);
    2538 had accumulated on this machine in a day of tests (1.4 GB).  The age: a starting
    process creates its lock file and takes the lock at once, so the sweep leaves files younger
    than that alone (Fast DDS also re-checks after locking that its file still exists).
    Returns (removed names, bytes freed)."""
    now = time.time()
    try:
        names = os.listdir(SHM_DIR)
    except OSError:
        return [], 0
    old, size = [], {}
    for n in names:
        if not (n.startswith(SHM_PREFIX) and n.endswith("_el")):
            continue
        base = n[:-3]
        try:
            if now - os.stat(os.path.join(SHM_DIR, n)).st_mtime < min_age_s:
                continue
            size[base] = os.stat(os.path.join(SHM_DIR, base)).st_size
        except OSError:
            size[base] = 0
        old.append(n)
    removed = remove_zombie_shm(old)
    gone = set(removed)
    return removed, sum(v for b, v in size.items() if b in gone)


def _signame(sig: int) -> str:
    try:
        return signal.Signals(sig).name
    except ValueError:
        return f"signal {sig}"


def write_params(path: str, params: dict, by_node: dict | None = None) -> None:
    """A ROS 2 parameters file: ``params`` for every node (``/**``), or ``by_node`` {node name:
    params}, one section per node (a composed process)."""
    sections = by_node if by_node is not None else {"**": params}
    lines = []
    for name, ps in sections.items():
        lines += [f"/{name}:", "  ros__parameters:"]
        for k, v in ps.items():
            lines.append(f"    {k}: {json.dumps(v)}")
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")


def dropout_windows(cfg) -> list:
    """[[sensor topic, first tick, end tick (exclusive)], ...] of the scenario's sensor dropout
    faults: the ticks at which the sensors node does not publish the topic (the autopilot node's
    parameter dropouts_json)."""
    from .core.faults import SENSOR_TARGETS, SENSOR_TOPIC_KEYS, FaultSchedule
    sched = FaultSchedule(cfg.faults, cfg.sim.control_rate_hz)
    by_key = dict(zip(SENSOR_TOPIC_KEYS, TP.SENSOR_TOPICS))
    n = int(round(cfg.sim.duration_s * cfg.sim.control_rate_hz))
    out = []
    for i, f in enumerate(sched.faults):
        if f.kind == "dropout" and f.target in SENSOR_TARGETS:
            out.append([by_key[SENSOR_TARGETS[f.target][2]], sched.k_on[i], min(sched.k_off[i], n + 1)])
    return out


def link_fault_windows(cfg, seed: int) -> dict:
    """The node parameter link_faults_json: ``{"rate_hz", "faults": [{id, topic, kind, k_on,
    k_off, probability | ticks, seed}]}`` of the scenario's ``link./<topic>`` faults (applied by
    every node to what it publishes on the topic: tow_msgs_py.linkfaults).  A drop fault's
    generator seed is drawn from ``faults.fault_rng(run seed, fault id)``."""
    from .core.faults import FaultSchedule, fault_rng, group_of
    sched = FaultSchedule(cfg.faults, cfg.sim.control_rate_hz)
    n = int(round(cfg.sim.duration_s * cfg.sim.control_rate_hz))
    out = []
    for i, f in enumerate(sched.faults):
        if group_of(f.target) != "link":
            continue
        w = {"id": f.id, "topic": f.target[len("link."):], "kind": f.kind,
             "k_on": sched.k_on[i], "k_off": min(sched.k_off[i], n + 1)}
        if f.kind == "drop":
            w["probability"] = float(f.probability)
            w["seed"] = int(fault_rng(seed, f.id).integers(0, 2**63 - 1))
        elif f.kind == "delay":
            w["ticks"] = int(f.ticks)
        out.append(w)
    return {"rate_hz": cfg.sim.control_rate_hz, "faults": out}


def trim_json_parameter(cfg) -> str:
    from .closedloop import build_plant
    _plant, tr = build_plant(cfg)
    d = tr.to_json()
    d["commands"] = [float(x) for x in np.asarray(tr.commands, float)]
    return json.dumps(d)


# --------------------------------------------------------------------------- the run
def run_network(cfg, args) -> dict:
    mode = args.mode
    if mode not in ("lockstep", "realtime"):
        raise ValueError(f"run_network: mode must be lockstep or realtime (got {mode!r})")
    t0 = time.perf_counter()
    out_dir = os.path.abspath(args.out)
    scenario = os.path.abspath(args.scenario)
    overrides = list(getattr(args, "set", None) or [])
    seed = cfg.seed if getattr(args, "seed", None) is None else int(args.seed)
    cfg = dataclasses.replace(cfg, seed=seed)
    net = cfg.network or NetworkConfig()
    quiet = bool(getattr(args, "quiet", False))
    external = getattr(args, "autopilot", "internal") == "external"
    sensors = cfg.sensors is not None
    rate = cfg.sim.control_rate_hz
    from tow_runtime.config import ConfigError
    if abs(cfg.record.clock_rate_hz - rate) > 1e-9:
        raise ConfigError(scenario, "record.clock_rate_hz",
                          f"network modes publish /clock every control tick: must equal "
                          f"sim.control_rate_hz ({rate})", cfg.record.clock_rate_hz)
    if cfg.controls.mode == "autopilot" and not sensors:
        raise ConfigError(scenario, "sensors", "controls.mode=autopilot needs a sensors section")

    def say(msg: str) -> None:
        if not quiet:
            print(f"tow-sil: {msg}", file=sys.stderr, flush=True)

    os.makedirs(os.path.join(out_dir, "logs"), exist_ok=True)
    os.makedirs(os.path.join(out_dir, "params"), exist_ok=True)
    bag = os.path.join(out_dir, "run.mcap")
    if os.path.exists(bag):
        os.remove(bag)
    from tow_msgs_py import dds
    # what earlier processes of this machine left in /dev/shm (a SIGKILLed run: its clean-up at
    # the end of run_network never ran)
    stale, stale_bytes = remove_stale_shm()
    if stale:
        say(f"removed {len(stale)} stale Fast DDS shared-memory files ({stale_bytes / 1e6:.1f} MB) left by "
            f"processes that died without releasing DDS")
    lease = None
    if getattr(args, "domain_id", None) is not None:
        domain = int(args.domain_id)
    else:
        lease = dds.allocate_domain_id()
        domain = lease.domain_id
    env = dds.ros_env(domain, network=bool(getattr(args, "network", False)))
    env.setdefault("NUMBA_CACHE_DIR", os.environ.get("NUMBA_CACHE_DIR",
                                                     os.path.join(sys.prefix, "numba_cache")))
    env["PYTHONUNBUFFERED"] = "1"
    env.setdefault("OPENBLAS_NUM_THREADS", "1")    # as tow_sim.cli: no spinning BLAS pools at start-up

    topo = topology(sensors, not external, faults=bool(cfg.faults))
    expect = expectations(topo, external, sensors, use_sim_time=bool(net.use_sim_time))
    # a link fault acts in the bench node that publishes the topic: a topic no bench node of
    # this run publishes (an external flight computer's, the operator's, the sensors' without
    # a sensors section) would be a fault that silently does nothing: refused
    from .core.faults import group_of, kill_tick
    if external and kill_tick(cfg.faults, "node.autopilot", rate)[0] >= 0:
        i = next(i for i, f in enumerate(cfg.faults) if f.target == "node.autopilot")
        raise ConfigError(scenario, f"faults[{i}].target",
                          f"fault {cfg.faults[i].id!r}: the flight computer is external (the bench "
                          f"kills only its own autopilot node)", "node.autopilot")
    bench_pub = {t for r in topo.values() for t in r["pub"]}
    for i, f in enumerate(cfg.faults):
        if group_of(f.target) == "link" and f.target[len("link."):] not in bench_pub:
            raise ConfigError(scenario, f"faults[{i}].target",
                              f"fault {f.id!r}: no node of this run's bench publishes "
                              f"{f.target[len('link.'):]} (link faults act in the bench's publishing node"
                              f"{'; the flight computer is external' if external else ''})", f.target)
    # the autopilot's trim is computed once the bench's processes are started (their start-up,
    # ~1 s of imports and kernel loading, overlaps the launcher's trim): see the start-up below
    need_trim = not external and cfg.controls.mode in ("trim", "autopilot")
    trim_json = ""
    common = {"scenario": scenario, "overrides_json": json.dumps(overrides), "seed": seed,
              "mode": mode, "control": "stdio", "executor": net.executor, "out_dir": out_dir,
              "lockstep_timeout_s": net.lockstep_timeout_s,
              "startup_timeout_s": net.startup_timeout_s,
              "diagnostics_rate_hz": net.diagnostics_rate_hz,
              # the protocol uses message stamps only; use_sim_time (default true, the
              # contract) makes the nodes' ROS clocks follow /clock
              "use_sim_time": bool(net.use_sim_time),
              "faults_json": json.dumps(list(getattr(args, "fault", None) or [])),
              "link_faults_json": json.dumps(link_fault_windows(cfg, seed)),
              # realtime: the tick chain's processes lock their memory at go (not the recorder)
              "memlock": bool(mode == "realtime" and net.realtime_memlock)}
    # scheduled node.<name> kills: the tick and fault id each killed node gets (kill_at_tick,
    # kill_fault_id; -1 = none)
    kills = {r: kill_tick(cfg.faults, f"node.{r}", rate) for r in ("autopilot", "sensors", "tug")}
    extra = {
        "plant": {"tug_node": True, "truth_every_tick": sensors, "external_fc": external,
                  "recorder_lag_ticks": net.recorder_lag_ticks, "end_timeout_s": net.end_timeout_s},
        "recorder": {"memlock": False, "end_timeout_s": net.end_timeout_s,
                     "canonical_topics_json": json.dumps(canonical_topics(topo))},
        "autopilot": {"control_rate_hz": rate, "n_ticks": int(round(cfg.sim.duration_s * rate)),
                      "controls_mode": cfg.controls.mode,
                      "fixed_cmd_json": json.dumps([float(x) for x in cfg.controls.fixed_rad]),
                      "trim_json": trim_json, "sensors": sensors,
                      "status_rate_hz": net.status_rate_hz,
                      "dropouts_json": json.dumps(dropout_windows(cfg)),
                      "kill_at_tick": kills["autopilot"][0], "kill_fault_id": kills["autopilot"][1]},
        "sensors": {"kill_at_tick": kills["sensors"][0], "kill_fault_id": kills["sensors"][1]},
        "tug": {"kill_at_tick": kills["tug"][0], "kill_fault_id": kills["tug"][1]},
    }
    # a node with a scheduled kill dies by SIGKILL, a real crash: it runs in its own process,
    # out of the composed bench process (which holds the plant and the recorder)
    own_process = [r for r in ("sensors", "tug") if r in topo and kills[r][0] >= 0]
    roles = [r for r in ROLES if r in topo]
    events: queue.Queue = queue.Queue()
    procs: dict[str, NodeProc] = {}
    status = {"error": None, "failed_node": None, "interrupted": False, "shm_stale_removed": len(stale)}
    stop_flag = threading.Event()
    shm_seen: set = set()        # Fast DDS shared-memory files of this run's node processes
    old_handlers = {}

    def on_signal(signum, _frame):
        status["interrupted"] = True
        stop_flag.set()

    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            old_handlers[sig] = signal.signal(sig, on_signal)
    t_start = t_go = t_end = None
    try:
        def role_params(role: str) -> None:
            write_params(os.path.join(out_dir, "params", f"{role}.yaml"),
                         {**common, "expect_json": json.dumps(expect[role]), **extra.get(role, {})})

        for role in roles:
            if not (role == "autopilot" and need_trim):
                role_params(role)
        say(f"{mode} network on ROS_DOMAIN_ID={domain} ({'network' if getattr(args, 'network', False) else 'loopback only'}): "
            + ", ".join(roles) + (" + external flight computer" if external else "")
            + (f" (composition bench: {', '.join(r for r in BENCH_ROLES if r in roles and r not in own_process)}"
               f" in one process" + (f"; {', '.join(own_process)} in its own: a scheduled kill"
                                     if own_process else "") + ")"
               if net.composition == "bench" else ""))
        prio = net.realtime_priority if mode == "realtime" else 0
        bench = [r for r in BENCH_ROLES if r in roles and r not in own_process] \
            if net.composition == "bench" else []
        if bench:
            # one process, one section per node (the same values as the per-node files)
            pfile = os.path.join(out_dir, "params", "bench.yaml")
            write_params(pfile, {}, by_node={
                P.NAMES[r]: {**common, "expect_json": json.dumps(expect[r]), **extra.get(r, {})}
                for r in bench})
            proc = NodeProc("bench", pfile, os.path.join(out_dir, "logs", "bench.log"), env, events,
                            rt_priority=prio, roles=bench)
            for r in bench:
                procs[r] = RoleProc(r, proc)
        for role in roles:
            if role == "autopilot" and need_trim:
                extra["autopilot"]["trim_json"] = trim_json_parameter(cfg)
                role_params(role)
            if role not in bench:
                procs[role] = NodeProc(role, os.path.join(out_dir, "params", f"{role}.yaml"),
                                       os.path.join(out_dir, "logs", f"{role}.log"), env, events,
                                       rt_priority=prio if role in RT_ROLES else 0)
        t_start = time.perf_counter()
        if prio > 0:
            sched = {r: scheduling_of(procs[r].pid) for r in roles if r in RT_ROLES}
            status["scheduling"] = sched
            if not all(v.get("policy") == "fifo" for v in sched.values()):
                got = ", ".join(f"{r} {v.get('policy')} nice {v.get('nice')}" for r, v in sched.items())
                msg = (f"note: SCHED_FIFO {prio} not permitted for the node processes (needs "
                       f"CAP_SYS_NICE or RLIMIT_RTPRIO; fell back to nice -10 where allowed): {got}")
                status.setdefault("notes", []).append(msg)
                print(f"tow-sil: {msg}", file=sys.stderr, flush=True)
        with open(os.path.join(out_dir, "nodes.json"), "w") as fh:
            json.dump({"launcher": os.getpid(), "domain_id": domain,
                       "nodes": {r: p.pid for r, p in procs.items()}}, fh)
        if external:
            say(f"waiting for an external flight computer on {TP.SURFACE_CMD} (ROS_DOMAIN_ID={domain})")

        def node_died(role: str, p: NodeProc) -> None:
            if status["error"] is None:
                fc_topics = {f"sub {TP.SURFACE_CMD}", f"pub {TP.SURFACE_CMD}"}
                if external and p.unmatched and set(p.unmatched) <= fc_topics:
                    # the node gave up waiting for the flight computer alone: that is what failed
                    status["failed_node"] = "flight_computer"
                    status["error"] = (
                        f"no external flight computer: nothing published {TP.SURFACE_CMD} on "
                        f"ROS_DOMAIN_ID={domain} within network.startup_timeout_s = "
                        f"{net.startup_timeout_s:g} s (it never started, exited or runs on another "
                        f"domain; {_describe(p)} stopped waiting for it)")
                    return
                if isinstance(p, RoleProc) and not p.error:
                    # a composed process died: the node whose error line it sent is the one
                    # that failed (its fail() or exception), not the process's first node
                    role = next((r for r in p.proc.roles if procs[r].error), role)
                    p = procs[role]
                status["failed_node"] = role
                status["error"] = (f"{_describe(p)} exited with code {p.exit_code}"
                                   + (f": {p.error}" if p.error else ""))

        def node_signalled(role: str, p: NodeProc, sig: int) -> None:
            """A node stopped by a signal (not the launcher's) before the end of the run."""
            if status["error"] is None:
                status["failed_node"] = role
                t = p.done.sim_time_s if role == "plant" else None
                if t is None:
                    t = p.done.ros_time_s
                at = f" at t = {t:.2f} s" if isinstance(t, (int, float)) else ""
                status["error"] = (f"{_describe(p)} was stopped by signal {sig} "
                                   f"({_signame(sig)}){at}, before the end of the scenario "
                                   f"({cfg.sim.duration_s:g} s)")
                say(f"error: {status['error']}")

        beat = [time.perf_counter(), 0.0]    # the plant's last progress line: wall time, sim t

        def handle(role: str, ev) -> None:
            """One control line of node ``role`` (None: the end of its process's output)."""
            p = procs[role]
            if isinstance(ev, P.Ready):
                p.ready = True
            elif isinstance(ev, P.Done):
                p.done = ev
                sig = p.stopped_by_signal()
                if sig is not None and not stop_flag.is_set():
                    node_signalled(role, p, sig)
            elif isinstance(ev, P.Error):
                p.error = ev.message
                p.unmatched = ev.unmatched
            elif isinstance(ev, P.FaultKill):
                p.planned_kill = ev
                say(f"fault {ev.fault!r}: node {role} killed as scheduled at "
                    f"t = {ev.t_s:.2f} s (tick {ev.tick})")
            elif isinstance(ev, P.FcLost):
                status["fc_lost"] = ev
                print(f"tow-sil: error: {ev.message}", file=sys.stderr, flush=True)
            elif isinstance(ev, P.FcSilent):
                status["fc_silent"] = ev
                print(f"tow-sil: error: {ev.message}", file=sys.stderr, flush=True)
            elif isinstance(ev, (P.Progress, P.Started)) and role == "plant":
                beat[0] = time.perf_counter()
                beat[1] = getattr(ev, "t", beat[1])
            if isinstance(ev, P.Progress) and not quiet and sys.stderr.isatty():
                print(f"\r{cfg.name}: t = {ev.t:7.2f} / {cfg.sim.duration_s:.2f} s",
                      end="", file=sys.stderr, flush=True)

        def pump(timeout: float) -> None:
            """Handle control lines and process exits for up to ``timeout`` s."""
            try:
                role, ev = events.get(timeout=timeout)
            except queue.Empty:
                role, ev = None, None
            while role is not None:
                handle(role, ev)
                try:
                    role, ev = events.get_nowait()
                except queue.Empty:
                    role = None
            for role, p in procs.items():
                if p.poll() is not None and p.done is None and status["error"] is None \
                        and p.planned_kill is None:
                    time.sleep(0.05)         # let the reader deliver its last lines
                    while not events.empty():
                        # every kind: a planned kill's 'fault_kill' may be among the last lines
                        handle(*events.get_nowait())
                    if p.done is None and p.planned_kill is None:
                        node_died(role, p)

        # ---- start-up
        deadline = time.perf_counter() + net.startup_timeout_s + 60.0   # + process start/imports
        while not all(p.ready for p in procs.values()):
            pump(0.05)
            if status["error"] or stop_flag.is_set():
                break
            if time.perf_counter() > deadline:
                waiting = [r for r, p in procs.items() if not p.ready]
                status["error"] = f"start-up timeout: not ready: {', '.join(waiting)}"
                break
        def capture_shm() -> None:
            for p in procs.values():
                if p.poll() is None:
                    shm_seen.update(shm_files_of(p.pid))

        capture_shm()
        if status["error"] is None and not stop_flag.is_set():
            t_go = time.perf_counter()
            say(f"all nodes matched in {t_go - t_start:.2f} s; running {cfg.sim.duration_s:g} s of simulated time")
            for p in procs.values():
                p.send(P.GO)
            # ---- run: until the plant is done; a plant without a progress line for hang_s is
            # hung (stopped, deadlocked): the run fails and its nodes are ended
            hang_s = (net.hang_timeout_s if net.hang_timeout_s is not None else
                      max(net.startup_timeout_s, net.lockstep_timeout_s) + net.end_timeout_s + 10.0)
            beat[0] = time.perf_counter()
            while procs["plant"].done is None:
                pump(0.1)
                if status["error"]:
                    break
                if stop_flag.is_set():
                    break
                quiet_s = time.perf_counter() - beat[0]
                if quiet_s > hang_s and procs["plant"].poll() is None:
                    status["failed_node"] = "plant"
                    status["error"] = (f"{_describe(procs['plant'])} made no progress for "
                                       f"{quiet_s:.1f} s (network.hang_timeout_s = {hang_s:g} s; "
                                       f"last simulated t = {beat[1]:.2f} s): hung; the nodes were "
                                       f"ended")
                    say(f"error: {status['error']}")
                    break
        if stop_flag.is_set() and status["error"] is None:
            status["error"] = "interrupted"
        t_end = time.perf_counter()
        if not quiet and sys.stderr.isatty():
            print("", file=sys.stderr)
        # ---- end: every node but the recorder finishes (or is stopped), then the recorder
        others = [r for r in roles if r != "recorder"]
        pd = procs["plant"].done or P.Done()
        if status["error"] is not None or pd.error or pd.interrupted:
            # the plant ended early: the other nodes will not get their last ticks
            for r in others:
                if procs[r].poll() is None:
                    procs[r].send(P.STOP)          # ends its loop; it reports 'done', waits for 'exit'
        elif procs.get("sensors") is not None and procs["sensors"].planned_kill is not None \
                and "autopilot" in procs and procs["autopilot"].poll() is None:
            # a scheduled node.sensors kill: the autopilot node waits for sensor data that no
            # longer comes (its last ticks cannot complete): stopped, not waited for
            procs["autopilot"].send(P.STOP)
        end = time.perf_counter() + net.end_timeout_s
        while time.perf_counter() < end and not all(
                procs[r].done is not None or procs[r].poll() is not None for r in others):
            pump(0.05)
        for r in others:
            if procs[r].done is None and procs[r].poll() is None:
                procs[r].stop_node(2.0)
        if any(isinstance(procs[r], RoleProc) for r in others):
            # a composed process: its stopped nodes report done (it keeps the recorder)
            end = time.perf_counter() + 2.0
            while time.perf_counter() < end and not all(
                    procs[r].done is not None or procs[r].poll() is not None for r in others):
                pump(0.05)
        pump(0.05)
        totals: dict[str, int] = {}
        for r in others:
            for topic, n in (procs[r].done.sent if procs[r].done is not None else {}).items():
                totals[topic] = totals.get(topic, 0) + int(n)
        rec = procs["recorder"]
        if rec.poll() is None:
            rec.send(P.expect_line(totals))
            end = time.perf_counter() + net.end_timeout_s + 5.0
            while rec.done is None and rec.poll() is None and time.perf_counter() < end:
                pump(0.05)
        # every node has reported (and waits for 'exit' so its last samples stay deliverable)
        capture_shm()
        if status.get("scheduling"):
            for r, v in status["scheduling"].items():
                v["locked_kib"] = PR.locked_kib(procs[r].pid)   # 0: not locked
        for r in roles:
            procs[r].send(P.EXIT)
        for r in roles:
            procs[r].stop(5.0)
        pump(0.05)
        for r in roles:
            if procs[r].done is None and procs[r].poll() is not None and status["error"] is None \
                    and procs[r].planned_kill is None:
                node_died(r, procs[r])
            sig = procs[r].stopped_by_signal()
            if sig is not None and not status["interrupted"]:
                node_signalled(r, procs[r], sig)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.stop(2.0)
            p.close()
        if all(p.poll() is not None for p in procs.values()):
            status["shm_removed"] = len(remove_zombie_shm(shm_seen))
        for sig, h in old_handlers.items():
            signal.signal(sig, h)
        if lease is not None:
            lease.release()

    return _summary(cfg, args, mode, scenario, seed, domain, out_dir, bag, procs, roles, status,
                    external, sensors, t0, t_start, t_go, t_end)


def _summary(cfg, args, mode, scenario, seed, domain, out_dir, bag, procs, roles, status,
             external, sensors, t0, t_start, t_go, t_end) -> dict:
    plant = (procs["plant"].done if "plant" in procs else None) or P.Done()
    rec = (procs["recorder"].done if "recorder" in procs else None) or P.Done()
    phys = plant.physics or {}
    error = status["error"] or plant.error
    fc_ev = status.get("fc_lost")
    lost = plant.flight_computer_lost or (
        {"t": fc_ev.t, "tick": fc_ev.tick, "message": fc_ev.message} if fc_ev is not None else None)
    killed = {r: procs[r].planned_kill for r in roles if procs[r].planned_kill is not None}
    failed = status["failed_node"]
    if lost and error is None and "autopilot" not in killed:
        # the run may have gone on (network.on_timeout=continue), but without its controller
        error = (f"flight computer lost at t = {lost.get('t_s', lost.get('t', 0.0)):.2f} s (no "
                 f"writer of {TP.SURFACE_CMD}); the rest of the run flew on the failsafe")
        failed = failed or "flight_computer"
    # a lockstep timeout no scheduled fault explains: the flight computer went silent (rule:
    # a run with a silent flight computer is never ok, whatever network.on_timeout says)
    sil_ev = status.get("fc_silent")
    silent = (plant.commands or {}).get("silent") or (
        {"t_s": sil_ev.t, "tick": sil_ev.tick} if sil_ev is not None else None)
    if silent and failed is None and not status["interrupted"] and (error is None or error == plant.error):
        who = "the external flight computer" if external else "the autopilot node"
        n = (plant.commands or {}).get("lockstep_timeouts", 0) - \
            (plant.commands or {}).get("lockstep_timeouts_faulted", 0)
        if mode == "lockstep":
            error = (f"flight computer silent: {who} sent no surface command for t = "
                     f"{silent['t_s']:.2f} s (tick {silent['tick']}) within network.lockstep_timeout_s, "
                     f"and no scheduled fault explains it ({max(n, 1)} such lockstep timeout(s))")
        else:
            error = (f"flight computer silent: {who} sent nothing for network.lockstep_timeout_s "
                     f"of real time up to t = {silent['t_s']:.2f} s (tick {silent['tick']}), and no "
                     f"scheduled fault explains it")
        error += f"; {plant.error}" if plant.error else ""
        failed = "flight_computer"
    warnings = []
    if "recorder" in procs and procs["recorder"].done is not None and not rec.complete \
            and error is None:
        if mode == "lockstep":
            error = f"recorder incomplete: {rec.missing}"
        else:   # real time never waits for the recorder: losses are reported, not a failure
            warnings.append(f"recorder incomplete (real-time mode does not wait for it): "
                            f"{rec.missing}")
            print(f"tow-sil: warning: {warnings[-1]}", file=sys.stderr)
    # A node that reported 'done' (its counts and results are in, the recorder's bag closed)
    # and then had to be ended by a signal at shutdown (the launcher's SIGINT/SIGKILL, or its
    # own SIGALRM backstop, when rclpy/Fast DDS hung in the DDS release) has lost nothing: that
    # is a warning.  Any other non-zero exit makes the run not ok.
    killed_after_done = [r for r in roles if procs[r].done is not None
                         and procs[r].exit_code is not None and procs[r].exit_code < 0
                         and procs[r].stopped_by_signal() is None]
    for r in killed_after_done:
        warnings.append(f"node {r} was ended by signal {-procs[r].exit_code} at shutdown, after "
                        f"reporting done (DDS release hung; its results are in)")
        print(f"tow-sil: warning: {warnings[-1]}", file=sys.stderr)
    # a node killed by its scheduled node.<name> fault (it said so before dying) is the fault,
    # not a crash: listed in node_kills, its exit code kept, the run judged on what followed
    bad_exit = [r for r in roles if procs[r].exit_code != 0 and r not in killed_after_done
                and not (r in killed and procs[r].exit_code == -signal.SIGKILL)]
    if bad_exit and error is None:       # say why the run is not ok
        error = "; ".join(
            f"node {r} exited with code {procs[r].exit_code}"
            + (" after reporting done" if procs[r].done is not None else "") for r in bad_exit)
    nodes = {}
    for r in roles:
        p = procs[r]
        d = p.done or P.Done()
        nodes[r] = {"pid": p.pid, "process": _proc_of(p).name,
                    "exit_code": p.exit_code, "log": p.log_path,
                    "ready": p.ready, "done": p.done is not None,
                    "sent": d.sent if p.done else None, "cpu_s": d.cpu_s,
                    "ros_time_s": d.ros_time_s, "cpu_run_s": d.cpu_run_s,
                    "node_cpu_s": d.node_cpu_s, "threads_cpu_s": d.threads_cpu_s,
                    "error": p.error}
        if d.profile:
            nodes[r]["profile"] = d.profile     # TOW_SIL_NODE_PROFILE=1
        if r == failed:
            nodes[r]["last_log_lines"] = p.tail()
    if failed == "flight_computer":
        print(f"tow-sil: error: {error}", file=sys.stderr)
    elif failed:
        lines = "\n  ".join(nodes[failed]["last_log_lines"])
        how = "died" if procs[failed].done is None else "was stopped"
        who = _describe(procs[failed]) if _proc_of(procs[failed]).composed else f"node {failed}"
        print(f"tow-sil: {who} {how} (exit {procs[failed].exit_code}); last lines of "
              f"{procs[failed].log_path}:\n  {lines}", file=sys.stderr)
    # the simulated time reached: the plant's own figure; a plant that died (no 'done') -> the
    # last /clock the recorder wrote, else the bag's
    sim_time, sim_src = phys.get("sim_time_s"), "plant"
    bag_final = None
    if os.path.exists(bag):
        from tow_msgs_py.bag import BagError, check_bag, read_raw
        try:
            bag_final = check_bag(bag)
        except (BagError, OSError):
            bag_final = False
    if sim_time is None:
        if rec.last_clock_ns is not None:
            sim_time, sim_src = rec.last_clock_ns / 1e9, "recorder"
        elif os.path.exists(bag):
            last = None
            try:
                for _t, _ty, lt, _pt, _d in read_raw(bag, [TP.CLOCK]):
                    last = lt if last is None or lt > last else last
            except Exception:  # noqa: BLE001
                pass
            sim_time, sim_src = (last / 1e9, "bag") if last is not None else (0.0, "none")
        else:
            sim_time, sim_src = 0.0, "none"
    if bag_final is False:
        warnings.append(f"{bag} is not finalised (its recorder did not close it): readable as it "
                        f"is; finalise a copy with: python -c \"from tow_msgs_py.bag import recover; "
                        f"recover('{bag}', '{os.path.join(out_dir, 'recovered.mcap')}')\"")
        print(f"tow-sil: warning: {warnings[-1]}", file=sys.stderr)
    wall = time.perf_counter() - t0
    loop_wall = phys.get("loop_wall_time_s")
    summary = {
        "scenario": cfg.name, "scenario_file": scenario,
        "overrides": list(getattr(args, "set", None) or []), "controls_mode": cfg.controls.mode,
        "mode": mode, "seed": seed,
        "ok": error is None and not bad_exit,
        "error": error, "failed_node": failed, "interrupted": status["interrupted"],
        "composition": (cfg.network or NetworkConfig()).composition,
        # the process of the failed node (a composed process holds several nodes)
        "failed_process": None if failed not in procs else {
            "name": _proc_of(procs[failed]).name, "pid": procs[failed].pid,
            "nodes": list(_proc_of(procs[failed]).roles)},
        "domain_id": domain, "network": bool(getattr(args, "network", False)),
        "autopilot": "external" if external else "internal",
        "sim_time_s": sim_time, "sim_time_source": sim_src, "wall_time_s": wall,
        "bag_finalised": bag_final,
        "startup_time_s": (t_go - t_start) if (t_go and t_start) else None,
        "loop_wall_time_s": loop_wall,
        "real_time_factor": phys.get("real_time_factor"),
        **command_summary(plant.commands),     # tow_sim.runsummary: the headless keys
        "flight_computer_lost": plant.flight_computer_lost,
        "flight_computer_silent": silent,
        "tug_trajectory": plant.tug_trajectory,
        "timing": plant.timing,
        "messages": rec.received, "recorder_complete": rec.complete,
        "faults": phys.get("faults", []),
        "node_kills": [{"fault": ev.fault, "node": r, "pid": procs[r].pid, "tick": ev.tick,
                        "t_s": ev.t_s, "exit_code": procs[r].exit_code, "sent": ev.sent}
                       for r, ev in killed.items()],
        "warnings": warnings + list(phys.get("fault_warnings") or []),
        "notes": list(status.get("notes") or []),
        "scheduling": status.get("scheduling"),
        "shm_files_removed": status.get("shm_removed"),
        "shm_stale_files_removed": status.get("shm_stale_removed"),
        "published_rates_hz": published_rates(cfg, sensors),
        "nodes": nodes, "bag": bag, "logs": os.path.join(out_dir, "logs"),
    }
    for k in PHYSICS_KEYS:       # tow_sim.runsummary: the keys of a headless summary
        if k in phys:
            summary[k] = phys[k]
    # link faults: what each publishing node did (seen, dropped, delayed, duplicated,
    # lost_at_end), summed over the nodes that publish the topic
    for row in summary["faults"]:
        if str(row.get("target", "")).startswith("link."):
            tot: dict = {}
            for r in roles:
                c = ((procs[r].done.link_faults if procs[r].done else None) or {}).get(row["id"])
                for key, v in (c or {}).items():
                    tot[key] = tot.get(key, 0) + int(v)
            row["link"] = tot or None
        if str(row.get("target", "")).startswith("node."):
            ev = killed.get(row["target"][len("node."):])
            row["killed_at_s"] = None if ev is None else ev.t_s
            if ev is not None and row.get("activated_s") is None:
                # killed at the tick the plant then never completed (on_timeout=stop): it acted
                row["activated_s"], row["active_ticks"] = ev.t_s, 1
                summary["warnings"] = [w for w in summary["warnings"]
                                       if not w.startswith(f"fault {row['id']!r} ")]
    with open(os.path.join(out_dir, "summary.json"), "w") as fh:
        json.dump(summary, fh, indent=2)
    return summary

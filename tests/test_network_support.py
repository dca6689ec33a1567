"""Helpers of the SIL network tests (tests/test_network_*.py); no tests here.

Every network run is a ``tow-sil run`` subprocess: it leases its own ROS_DOMAIN_ID (the
launcher's allocate_domain_id) and starts its nodes with tow_msgs_py.dds.ros_env (loopback).
Runs are short (a few hundred ticks) so the network test files stay within ~3 minutes on 2 cores.
"""
import fcntl
import json
import os
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "config" / "scenarios"
CASE1 = str(SCENARIOS / "case1_lateral_maneuver.yaml")
TRIM = str(SCENARIOS / "towed_trim.yaml")
FC = str(Path(__file__).resolve().parent / "fc_minimal.py")


def shared(tmp_path_factory, name: str, make):
    """``make(dir) -> JSON-able`` once per test session, shared by every pytest-xdist worker.

    xdist may hand the tests of one module to both workers, which would each build the module's
    fixture (the same network runs twice); the first worker builds it under a file lock, the
    other waits and reads the result (paths in it stay valid: one session's temp root)."""
    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = root.parent
    d = root / f"shared_{name}"
    d.mkdir(parents=True, exist_ok=True)
    result = d / "result.json"
    with open(d / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if result.exists():
            return json.loads(result.read_text())
        out = make(d)
        result.write_text(json.dumps(out))
        return out


def tow_sil_cmd(*args) -> list:
    return [sys.executable, "-m", "tow_sim.cli", *map(str, args)]


def run_tow_sil(*args, timeout: float = 240.0, env=None) -> subprocess.CompletedProcess:
    return subprocess.run(tow_sil_cmd(*args), capture_output=True, text=True, timeout=timeout,
                          env=env, cwd=str(REPO))


def start_tow_sil(*args, env=None) -> subprocess.Popen:
    return subprocess.Popen(tow_sil_cmd(*args), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env, cwd=str(REPO))


def summary(out_dir) -> dict:
    with open(Path(out_dir) / "summary.json") as fh:
        return json.load(fh)


def wait_for_file_text(path, text: str, timeout: float, proc=None) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            if text in Path(path).read_text(errors="replace"):
                return True
        except OSError:
            pass
        if proc is not None and proc.poll() is not None:
            return False
        time.sleep(0.05)
    return False


def node_pids(out_dir, timeout: float = 60.0) -> dict:
    p = Path(out_dir) / "nodes.json"
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if p.exists():
            try:
                return json.loads(p.read_text())
            except ValueError:
                pass
        time.sleep(0.05)
    raise TimeoutError(f"{p} not written")


def rosbags_read(path) -> dict:
    """{topic: [(log_time_ns, msg), ...]} read with rosbags (an independent reader)."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    out: dict = {}
    with AnyReader([Path(path)], default_typestore=store) as reader:
        for c, ts, raw in reader.messages():
            out.setdefault(c.topic, []).append((ts, reader.deserialize(raw, c.msgtype)))
    return out


def raw_by_topic(path) -> dict:
    """{topic: sorted [(log_time_ns, cdr bytes)]} via tow_msgs_py.bag (works on cut-short files)."""
    from tow_msgs_py.bag import read_raw
    out: dict = {}
    for topic, _ty, lt, _pt, data in read_raw(str(path)):
        out.setdefault(topic, []).append((lt, bytes(data)))
    for v in out.values():
        v.sort()
    return out


# ----------------------------------------------------------------------------- sockets
def _socket_inodes(pid: int) -> set:
    out = set()
    fd_dir = f"/proc/{pid}/fd"
    try:
        for fd in os.listdir(fd_dir):
            try:
                link = os.readlink(os.path.join(fd_dir, fd))
            except OSError:
                continue
            if link.startswith("socket:["):
                out.add(link[8:-1])
    except OSError:
        pass
    return out


def _decode(addr_hex: str, v6: bool) -> str:
    ip_hex, port_hex = addr_hex.split(":")
    raw = bytes.fromhex(ip_hex)
    if v6:
        raw = b"".join(struct.pack("<I", struct.unpack(">I", raw[i:i + 4])[0]) for i in range(0, 16, 4))
        return f"[{socket.inet_ntop(socket.AF_INET6, raw)}]:{int(port_hex, 16)}"
    return f"{socket.inet_ntop(socket.AF_INET, raw[::-1])}:{int(port_hex, 16)}"


def inet_sockets(pid: int) -> list:
    """[(proto, local address)] of the IP sockets process ``pid`` holds."""
    inodes = _socket_inodes(pid)
    found = []
    for proto in ("udp", "udp6", "tcp", "tcp6"):
        try:
            lines = Path(f"/proc/{pid}/net/{proto}").read_text().splitlines()[1:]
        except OSError:
            continue
        for ln in lines:
            f = ln.split()
            if len(f) > 9 and f[9] in inodes:
                found.append((proto, _decode(f[1], proto.endswith("6"))))
    return found


def is_loopback(addr: str) -> bool:
    host = addr.rsplit(":", 1)[0].strip("[]")
    return host.startswith("127.") or host == "::1"


def external_run(out_dir, duration, fc_args, sets=(), mode="lockstep"):
    """A Case 1 run (lockstep unless ``mode``) with --autopilot external and tests/fc_minimal.py
    (``fc_args``) as the flight computer on the run's own domain; returns (lease, launcher, fc)
    for :func:`finish_external`."""
    from tow_msgs_py import dds
    lease = dds.allocate_domain_id()
    env = dds.ros_env(lease.domain_id)
    launcher = start_tow_sil("run", CASE1, "--mode", mode, "--autopilot", "external",
                             "--domain-id", lease.domain_id, "--out", out_dir, "--quiet",
                             "--set", f"sim.duration_s={duration}", *sets)
    fc = subprocess.Popen([sys.executable, FC, "--idle-exit", "3", *fc_args], env=env,
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return lease, launcher, fc


def finish_external(lease, launcher, fc, timeout=240):
    """Wait for both processes (killing what is left on a timeout), release the domain."""
    try:
        _lo, le = launcher.communicate(timeout=timeout)
        fo, fe = fc.communicate(timeout=60)
    finally:
        for p in (launcher, fc):
            if p.poll() is None:
                p.kill()
        lease.release()
    return {"rc": launcher.returncode, "stderr": le, "fc_out": fo, "fc_err": fe}

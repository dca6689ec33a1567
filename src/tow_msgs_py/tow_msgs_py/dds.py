"""The DDS environment of every tow-sil process, and ROS_DOMAIN_ID allocation.

:func:`ros_env` returns the environment a process started by tow-sil must get; the launcher,
the tests and the bench all use it.  By default DDS stays on this machine:

  * ``RMW_IMPLEMENTATION=rmw_fastrtps_cpp``;
  * ``FASTDDS_DEFAULT_PROFILES_FILE`` / ``FASTRTPS_DEFAULT_PROFILES_FILE`` = the shipped Fast DDS
    profile (:func:`profile_path`): UDPv4 on 127.0.0.1 only + shared memory, no builtin
    transports, unicast discovery to 127.0.0.1, no multicast;
  * ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT`` - deliberately *not* LOCALHOST: with
    LOCALHOST, rmw_fastrtps (Jazzy, ``rmw_fastrtps_shared_cpp/src/participant.cpp``) appends its
    own SHM transport and a UDPv4 transport without any interface whitelist to whatever the XML
    profile configured, and that transport opens sockets on 0.0.0.0 and on every interface
    address (seen in ``tests/test_dds_isolation.py``); no XML option can remove a transport the
    RMW adds in code.  With SUBNET, rmw_fastrtps adds the multicast group 239.255.0.1 to the
    initial peers (multicast announcements).  SYSTEM_DEFAULT is the one value for which the RMW
    leaves the profile as it is;
  * ``ROS_DOMAIN_ID`` (use :func:`allocate_domain_id` so parallel runs never share one);
  * ``AMENT_PREFIX_PATH=sys.prefix`` (the venv holds every ROS package; ament_index needs it);
  * ``ROS_LOCALHOST_ONLY``, ``ROS_STATIC_PEERS``, ``ROS_DISCOVERY_SERVER`` and
    ``ROS_SUPER_CLIENT`` are removed (they would override or extend the profile).

Test hook (fault injection, not a user setting): ``TOW_SIL_FAULT_SHM_PORT_QUEUE=N`` in ``base``
points the profile variables at a copy of the shipped profile whose shared-memory transport has a
port queue of N messages (shipped: 2048), written once to the temp directory.  A small queue makes
the transport drop samples on every burst (as a stalled reader does), so a test can show that the
reliable repair (heartbeat period in the profile) recovers every one of them;
``TOW_SIL_FAULT_DEFAULT_HEARTBEAT=1`` drops the profile's data-writer section (Fast DDS's default
3 s heartbeat, the setting before the fix) so that ``bench/bench_dds_repair.py`` can compare.

``network=True`` (real flight computer on another host): ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``
and the profile variables point at :func:`network_profile_path`: the shipped profile with its
transports and participant profile removed (Fast DDS's default transports and multicast
discovery, so that other hosts are reached) and its data-writer profile kept (the 50 ms
reliable heartbeat: the recorder's repair of a dropped sample works as on loopback; with Fast
DDS's 3 s default a stalled reader loses samples, ``bench/bench_dds_repair.py``).
"""
from __future__ import annotations

import errno
import fcntl
import os
import sys
from collections.abc import Mapping

__all__ = ["profile_path", "repo_profile_path", "network_profile_path", "network_profile_text", "ros_env",
           "allocate_domain_id", "DomainLease", "DOMAIN_LOCK_DIR", "DOMAIN_ID_RANGE", "PROFILE_FILENAME"]

PROFILE_FILENAME = "fastdds_loopback.xml"
DOMAIN_LOCK_DIR = "/tmp/tow-sil-domains"
DOMAIN_ID_RANGE = range(1, 101)      # 1..100
FAULT_SHM_QUEUE_VAR = "TOW_SIL_FAULT_SHM_PORT_QUEUE"
FAULT_DEFAULT_HEARTBEAT_VAR = "TOW_SIL_FAULT_DEFAULT_HEARTBEAT"

_PKG_DIR = os.path.dirname(os.path.abspath(__file__))
_REMOVE_ALWAYS = ("ROS_LOCALHOST_ONLY", "ROS_DISCOVERY_SERVER", "ROS_SUPER_CLIENT")
_PROFILE_VARS = ("FASTDDS_DEFAULT_PROFILES_FILE", "FASTRTPS_DEFAULT_PROFILES_FILE")


def profile_path() -> str:
    """Absolute path of the Fast DDS profile shipped as package data of tow_msgs_py
    (a byte-identical copy of ``config/dds/fastdds_loopback.xml`` in the repository)."""
    p = os.path.join(_PKG_DIR, PROFILE_FILENAME)
    if not os.path.isfile(p):
        raise FileNotFoundError(f"Fast DDS profile missing from the package: {p}")
    return p


def repo_profile_path() -> str | None:
    """``<repo>/config/dds/fastdds_loopback.xml`` when running from a source tree, else None."""
    p = os.path.normpath(os.path.join(_PKG_DIR, "..", "..", "..", "config", "dds",
                                      PROFILE_FILENAME))
    return p if os.path.isfile(p) else None


def _derived_profile(text: str, tag: str) -> str:
    """Write ``text`` (a profile derived from the shipped one) once per user to the temp
    directory, atomically, and return its path."""
    import tempfile
    path = os.path.join(tempfile.gettempdir(), f"tow-sil-fastdds-{tag}-{os.getuid()}.xml")
    tmp = f"{path}.{os.getpid()}"
    with open(tmp, "w") as fh:
        fh.write(text)
    os.replace(tmp, path)
    return path


def network_profile_text() -> str:
    """The profile of ``ros_env(..., network=True)``: the shipped profile without its
    ``transport_descriptors`` and ``participant`` sections (so the participant has Fast DDS's
    default transports, UDPv4 on every interface + SHM, and multicast discovery), with its
    data-writer profile (the heartbeat) as shipped."""
    import re
    with open(profile_path()) as fh:
        text = fh.read()
    for tag in ("transport_descriptors", "participant"):
        text, count = re.subn(rf"\n *<{tag}[ >].*?</{tag}>", "", text, flags=re.S)
        if count != 1:
            raise RuntimeError(f"{profile_path()}: one <{tag}> section expected")
    if "<data_writer" not in text:
        raise RuntimeError(f"{profile_path()}: no <data_writer> profile")
    head = ("<!--\n  tow-sil: Fast DDS profile of network-mode runs, written by tow_msgs_py.dds.network_profile_text\n"
            "  from the shipped fastdds_loopback.xml: its data-writer profile only (every writer's reliable\n"
            "  heartbeat every 50 ms); the participant keeps Fast DDS's default transports and discovery.\n-->\n")
    text, count = re.subn(r"<!--.*?-->\n", lambda _m: head, text, count=1, flags=re.S)
    if count != 1:
        raise RuntimeError(f"{profile_path()}: the header comment expected")
    return re.sub(r"\n\s*\n", "\n", text)


def network_profile_path() -> str:
    """Path of :func:`network_profile_text` written to the temp directory."""
    return _derived_profile(network_profile_text(), "network")


def _fault_profile(queue: str | None, default_heartbeat: bool) -> str:
    """The shipped profile with the SHM port queue set to ``queue`` messages (None: as shipped)
    and, with ``default_heartbeat``, without its data-writer profile (Fast DDS's 3 s heartbeat:
    the setting before the fix, for bench/bench_dds_repair.py).  Test hooks."""
    import re
    with open(profile_path()) as fh:
        text = fh.read()
    tag = []
    if queue is not None:
        try:
            n = int(queue)
        except ValueError:
            n = 0
        if not 1 <= n <= 2048:
            raise ValueError(f"{FAULT_SHM_QUEUE_VAR}={queue!r}: an integer 1..2048 expected")
        text, count = re.subn(r"<port_queue_capacity>\d+</port_queue_capacity>",
                              f"<port_queue_capacity>{n}</port_queue_capacity>", text)
        if count != 1:
            raise RuntimeError(f"{profile_path()}: one SHM port_queue_capacity expected")
        tag.append(f"shm-queue-{n}")
    if default_heartbeat:
        text, count = re.subn(r"\n *<data_writer .*?</data_writer>", "", text, flags=re.S)
        if count != 1:
            raise RuntimeError(f"{profile_path()}: one data_writer profile expected")
        tag.append("default-heartbeat")
    return _derived_profile(text, "-".join(tag))


def ros_env(domain_id: int, network: bool = False,
            base: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment (a new dict; ``base`` defaults to ``os.environ``) for a tow-sil process
    on ROS domain ``domain_id``.  See the module doc for every variable and why."""
    if isinstance(domain_id, bool) or not isinstance(domain_id, int):
        domain_id = int(getattr(domain_id, "domain_id", domain_id))
    if not 0 <= domain_id <= 232:
        raise ValueError(f"ROS_DOMAIN_ID must be in 0..232 (got {domain_id})")
    env = dict(os.environ if base is None else base)
    env["RMW_IMPLEMENTATION"] = "rmw_fastrtps_cpp"
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["AMENT_PREFIX_PATH"] = sys.prefix
    for k in _REMOVE_ALWAYS:
        env.pop(k, None)
    if network:
        path = network_profile_path()
        for k in _PROFILE_VARS:
            env[k] = path
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
    else:
        path = profile_path()
        if env.get(FAULT_SHM_QUEUE_VAR) or env.get(FAULT_DEFAULT_HEARTBEAT_VAR):
            path = _fault_profile(env.get(FAULT_SHM_QUEUE_VAR) or None,
                                  bool(env.get(FAULT_DEFAULT_HEARTBEAT_VAR)))
        for k in _PROFILE_VARS:
            env[k] = path
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"
        env.pop("ROS_STATIC_PEERS", None)
    return env


class DomainLease:
    """A ROS_DOMAIN_ID reserved for this process (an exclusive ``flock`` on
    ``/tmp/tow-sil-domains/<id>.lock``).  Released by :meth:`release` / :meth:`close`, on exit
    of a ``with`` block, or when the process ends (the kernel drops the lock).  The descriptor
    is not inherited by child processes."""

    def __init__(self, domain_id: int, fd: int, path: str):
        self.domain_id = domain_id
        self.path = path
        self._fd = fd

    def __int__(self) -> int:
        return self.domain_id

    def __index__(self) -> int:
        return self.domain_id

    @property
    def held(self) -> bool:
        return self._fd >= 0

    def release(self) -> None:
        if self._fd >= 0:
            try:
                fcntl.flock(self._fd, fcntl.LOCK_UN)
            finally:
                os.close(self._fd)
                self._fd = -1

    close = release

    def __enter__(self) -> "DomainLease":
        return self

    def __exit__(self, *exc) -> bool:
        self.release()
        return False

    def __del__(self):
        try:
            self.release()
        except Exception:  # noqa: BLE001
            pass

    def __repr__(self) -> str:
        return f"DomainLease(domain_id={self.domain_id}, held={self.held})"


def allocate_domain_id(lock_dir: str = DOMAIN_LOCK_DIR, ids=DOMAIN_ID_RANGE) -> DomainLease:
    """Reserve a ROS_DOMAIN_ID in 1..100 not held by another tow-sil run on this machine.

    Tries the ids starting at one derived from the pid (so concurrent callers rarely contend)
    and returns the first whose lock file can be locked.  Raises RuntimeError if all are taken.
    """
    os.makedirs(lock_dir, mode=0o1777, exist_ok=True)
    try:
        os.chmod(lock_dir, 0o1777)
    except OSError:
        pass
    ids = list(ids)
    start = os.getpid() % len(ids)
    for i in ids[start:] + ids[:start]:
        path = os.path.join(lock_dir, f"{i}.lock")
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
        except OSError:
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                continue
            raise
        try:
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
        except OSError:
            pass
        return DomainLease(i, fd, path)
    raise RuntimeError(f"no free ROS_DOMAIN_ID in {ids[0]}..{ids[-1]} (locks in {lock_dir})")

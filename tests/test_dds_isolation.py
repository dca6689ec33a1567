"""DDS isolation: with ros_env() two rclpy processes talk over loopback/SHM only.

The check runs in a private network namespace (``unshare -n``, root) that has, besides ``lo``,
a veth interface with the address 192.0.2.77 (TEST-NET-1, exists only inside the namespace,
so nothing can leave the machine).  For every socket of the two processes (found through
/proc/<pid>/fd -> /proc/<pid>/net/{udp,udp6,tcp,tcp6}) the bound address must be loopback, and
the namespace's multicast counters (IpExt OutMcastPkts, veth tx packets) must not move.
Two control runs in the same namespace prove the check can fail: Fast DDS without the profile
(multicast + wildcard sockets), and the profile with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
(rmw_fastrtps adds an unrestricted UDPv4 transport: sockets on 0.0.0.0 and 192.0.2.77).
Without the privilege for a namespace only the socket check of the profile run is done, on the
host (no control runs there: they would send multicast on the real interfaces).
"""
import json
import os
import pathlib
import shutil
import subprocess
import sys
import textwrap

import pytest

from tow_msgs_py import dds

REPO = pathlib.Path(__file__).resolve().parents[1]

NODE = textwrap.dedent("""
    import sys, threading, time
    import rclpy
    from std_msgs.msg import String
    role = sys.argv[1]
    rclpy.init()
    node = rclpy.create_node("iso_" + role)
    quit_ev = threading.Event()
    threading.Thread(target=lambda: (sys.stdin.readline(), quit_ev.set()), daemon=True).start()
    got = []
    if role == "pub":
        pub = node.create_publisher(String, "/tow_sil_iso", 10)
    else:
        node.create_subscription(String, "/tow_sil_iso", lambda m: got.append(m.data), 10)
    print("READY", flush=True)
    t0 = time.time()
    while not quit_ev.is_set() and time.time() - t0 < 30:
        if role == "pub":
            pub.publish(String(data="hello"))
        rclpy.spin_once(node, timeout_sec=0.02)
        if len(got) == 1:
            print("GOT", got[0], flush=True)
            got.append(None)
    node.destroy_node()
    rclpy.shutdown()
""")

HELPER = textwrap.dedent(r"""
    import json, os, socket, subprocess, sys, time
    cfgs = json.loads(sys.argv[1]); node_src = sys.argv[2]; in_netns = sys.argv[3] == "1"

    def sh(*cmd):
        subprocess.run(cmd, check=True, capture_output=True)

    if in_netns:
        sh("ip", "link", "set", "lo", "up")
        sh("ip", "link", "add", "v0", "type", "veth", "peer", "name", "v1")
        for dev in ("v0", "v1"):
            try:
                with open(f"/proc/sys/net/ipv6/conf/{dev}/disable_ipv6", "w") as fh:
                    fh.write("1")
            except OSError:
                pass
        sh("ip", "addr", "add", "192.0.2.77/24", "dev", "v0")
        sh("ip", "link", "set", "v1", "up")
        sh("ip", "link", "set", "v0", "up")
        sh("ip", "route", "add", "224.0.0.0/4", "dev", "v0")

    def out_mcast():
        lines = open("/proc/net/netstat").read().splitlines()
        for a, b in zip(lines, lines[1:]):
            if a.startswith("IpExt:") and b.startswith("IpExt:"):
                return int(b.split()[a.split().index("OutMcastPkts")])
        return None

    def tx(dev="v0"):
        for ln in open("/proc/net/dev").read().splitlines()[2:]:
            name, data = ln.split(":", 1)
            if name.strip() == dev:
                return int(data.split()[9])
        return None

    def addr(hexaddr):
        ip, port = hexaddr.split(":")
        raw = bytes.fromhex(ip)
        if len(raw) == 4:
            return socket.inet_ntop(socket.AF_INET, raw[::-1]), int(port, 16)
        words = b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4))
        return socket.inet_ntop(socket.AF_INET6, words), int(port, 16)

    def sockets(pid):
        inodes = set()
        for fd in os.listdir(f"/proc/{pid}/fd"):
            try:
                link = os.readlink(f"/proc/{pid}/fd/{fd}")
            except OSError:
                continue
            if link.startswith("socket:["):
                inodes.add(link[8:-1])
        out = []
        for proto in ("udp", "udp6", "tcp", "tcp6"):
            try:
                lines = open(f"/proc/{pid}/net/{proto}").read().splitlines()[1:]
            except OSError:
                continue
            for ln in lines:
                f = ln.split()
                if f[9] in inodes:
                    out.append([proto, *addr(f[1])])
        return out

    results = []
    for cfg in cfgs:
        env = cfg["env"]
        m0, t0 = out_mcast(), tx()
        procs = {r: subprocess.Popen([sys.executable, "-c", node_src, r], env=env,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True)
                 for r in ("sub", "pub")}
        res = {"name": cfg["name"], "got": False}
        try:
            line = ""
            deadline = time.time() + 25
            while time.time() < deadline:
                line = procs["sub"].stdout.readline()
                if not line or line.startswith("GOT"):
                    break
            res["got"] = line.startswith("GOT")
            time.sleep(0.3)      # let both settle (all transports/sockets are open by now)
            res["sockets"] = {r: sockets(p.pid) for r, p in procs.items()}
        finally:
            for p in procs.values():
                try:
                    p.stdin.write("quit\n"); p.stdin.flush()
                except OSError:
                    pass
            errs = {}
            for r, p in procs.items():
                try:
                    _, err = p.communicate(timeout=15)
                except subprocess.TimeoutExpired:
                    p.kill(); _, err = p.communicate()
                errs[r] = err[-4000:]
            res["stderr"] = errs
        m1, t1 = out_mcast(), tx()
        res["out_mcast"] = None if m0 is None else m1 - m0
        res["veth_tx"] = None if t0 is None else t1 - t0
        results.append(res)
    print(json.dumps(results))
""")


def _loopback(addr: str) -> bool:
    return addr.startswith("127.") or addr == "::1"


def _wildcard(addr: str) -> bool:
    return addr in ("0.0.0.0", "::")


def _netns_available() -> bool:
    if shutil.which("unshare") is None or shutil.which("ip") is None or os.geteuid() != 0:
        return False
    r = subprocess.run(["unshare", "-n", "ip", "link", "add", "v0", "type", "veth", "peer",
                        "name", "v1"], capture_output=True)
    return r.returncode == 0


def _run(cfgs, netns: bool):
    cmd = [sys.executable, "-c", HELPER, json.dumps(cfgs), NODE, "1" if netns else "0"]
    if netns:
        cmd = ["unshare", "-n", "--"] + cmd
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=150)
    assert r.returncode == 0, r.stderr[-3000:]
    return {res["name"]: res for res in json.loads(r.stdout.strip().splitlines()[-1])}


@pytest.fixture(scope="module")
def runs():
    domain = int(os.environ.get("ROS_DOMAIN_ID", "0")) or 1
    env = dds.ros_env(domain)
    cfgs = [{"name": "profile", "env": env}]
    netns = _netns_available()
    if netns:
        bare = {k: v for k, v in env.items() if k not in
                ("FASTDDS_DEFAULT_PROFILES_FILE", "FASTRTPS_DEFAULT_PROFILES_FILE")}
        bare["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
        localhost = dict(env, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        cfgs += [{"name": "no_profile", "env": bare},
                 {"name": "profile_localhost", "env": localhost},
                 # --network (tow_msgs_py.dds.network_profile_text): only inside the namespace,
                 # whose veth leads nowhere
                 {"name": "network", "env": dds.ros_env(domain, network=True)}]
    return netns, _run(cfgs, netns)


def test_profile_exchanges_on_loopback_only(runs):
    netns, res = runs
    r = res["profile"]
    assert r["got"], r["stderr"]
    for role, err in r["stderr"].items():
        assert "XMLPARSER" not in err and "Error" not in err, (role, err)
    socks = [s for role in ("pub", "sub") for s in r["sockets"][role]]
    assert socks, "no sockets found for the rclpy processes"
    non_loop = [s for s in socks if not _loopback(s[1])]
    # the strict claim: every socket is bound to a loopback address (no wildcard either)
    assert non_loop == [], non_loop
    assert all(s[0] == "udp" for s in socks), socks        # UDPv4 only (SHM for data)
    if netns:
        assert r["out_mcast"] == 0, r
        assert r["veth_tx"] == 0, r


def test_control_runs_detect_leaks(runs):
    netns, res = runs
    if not netns:
        pytest.skip("needs a private network namespace (root + unshare) for the control runs")
    bare = res["no_profile"]
    assert bare["got"]
    socks = [s for role in ("pub", "sub") for s in bare["sockets"][role]]
    assert any(_wildcard(s[1]) for s in socks), socks
    assert bare["out_mcast"] > 0 and bare["veth_tx"] > 0, bare
    # the finding behind ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT in ros_env():
    lh = res["profile_localhost"]
    assert lh["got"]
    socks = [s for role in ("pub", "sub") for s in lh["sockets"][role]]
    assert any(s[1] == "192.0.2.77" for s in socks) and any(_wildcard(s[1]) for s in socks), socks


def test_network_mode_profile_is_accepted_and_reaches_off_loopback(runs):
    """ros_env(network=True) in the private namespace: Fast DDS loads the derived profile (no
    XML parser error: a file it cannot parse prints one; the two processes exchange), and the participant has its default
    transports and discovery: wildcard sockets, multicast out of the (dead-end) veth - what
    reaches a flight computer on another host."""
    netns, res = runs
    if not netns:
        pytest.skip("needs a private network namespace (root + unshare): network mode sends discovery off loopback")
    r = res["network"]
    assert r["got"], r["stderr"]
    for role, err in r["stderr"].items():
        assert "XMLPARSER" not in err and "Error" not in err, (role, err)
    socks = [s for role in ("pub", "sub") for s in r["sockets"][role]]
    assert any(_wildcard(s[1]) for s in socks), socks
    assert r["out_mcast"] > 0 and r["veth_tx"] > 0, r


def test_profile_file_valid_and_shipped():
    pkg = pathlib.Path(dds.profile_path())
    repo = REPO / "config" / "dds" / "fastdds_loopback.xml"
    assert pkg.is_absolute() and pkg.read_bytes() == repo.read_bytes()
    assert dds.repo_profile_path() == str(repo)
    xsd = pathlib.Path(sys.prefix) / "share" / "fastRTPS_profiles.xsd"
    if shutil.which("xmllint") and xsd.exists():
        r = subprocess.run(["xmllint", "--noout", "--schema", str(xsd), str(repo)],
                           capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
    import xml.etree.ElementTree as ET
    ns = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    root = ET.parse(repo).getroot()
    part = root.find(".//f:participant", ns)
    assert part.get("is_default_profile") == "true"
    assert part.find(".//f:useBuiltinTransports", ns).text == "false"
    wl = [a.text for a in root.findall(".//f:interfaceWhiteList/f:address", ns)]
    assert wl == ["127.0.0.1"]
    assert {t.text for t in root.findall(".//f:transport_descriptor/f:type", ns)} == \
        {"UDPv4", "SHM"}
    for tag in ("metatrafficUnicastLocatorList", "initialPeersList"):
        addrs = [a.text for a in root.findall(f".//f:{tag}//f:address", ns)]
        assert addrs == ["127.0.0.1"], tag
    assert root.find(".//f:metatrafficMulticastLocatorList", ns) is None
    # the reliable repair: every writer (the default data_writer profile) heartbeats every 50 ms
    # (tests/test_network_faults.py shows what the 3 s default lost); the SHM port queue
    writer = root.find(".//f:data_writer", ns)
    assert writer.get("is_default_profile") == "true"
    hb = writer.find("f:times/f:heartbeatPeriod", ns)
    assert int(hb.find("f:sec", ns).text) == 0 and int(hb.find("f:nanosec", ns).text) == 50_000_000
    assert root.find(".//f:port_queue_capacity", ns).text == "2048"


def test_shm_port_queue_test_hook():
    """TOW_SIL_FAULT_SHM_PORT_QUEUE points at a copy of the shipped profile that differs in the
    port queue only; a bad value names the variable."""
    e = dds.ros_env(3, base={"TOW_SIL_FAULT_SHM_PORT_QUEUE": "64"})
    path = e["FASTDDS_DEFAULT_PROFILES_FILE"]
    assert path == e["FASTRTPS_DEFAULT_PROFILES_FILE"] != dds.profile_path()
    shipped = pathlib.Path(dds.profile_path()).read_text()
    assert pathlib.Path(path).read_text() == shipped.replace(
        "<port_queue_capacity>2048</port_queue_capacity>", "<port_queue_capacity>64</port_queue_capacity>")
    for bad in ("0", "x", "4096"):
        with pytest.raises(ValueError, match="TOW_SIL_FAULT_SHM_PORT_QUEUE"):
            dds.ros_env(3, base={"TOW_SIL_FAULT_SHM_PORT_QUEUE": bad})
    # TOW_SIL_FAULT_DEFAULT_HEARTBEAT: the same without the data-writer profile (Fast DDS's 3 s)
    old = dds.ros_env(3, base={"TOW_SIL_FAULT_DEFAULT_HEARTBEAT": "1"})["FASTDDS_DEFAULT_PROFILES_FILE"]
    text = pathlib.Path(old).read_text()
    assert "<data_writer" not in text and "heartbeatPeriod" not in text
    assert text.count("\n") == shipped.count("\n") - (shipped.count("\n", shipped.index("<data_writer"),
                                                                     shipped.index("</data_writer>")) + 1)
    assert "<port_queue_capacity>2048</port_queue_capacity>" in text and "interfaceWhiteList" in text


def test_ros_env_variables():
    base = {"PATH": "/bin", "ROS_LOCALHOST_ONLY": "1", "ROS_STATIC_PEERS": "10.0.0.1",
            "ROS_DISCOVERY_SERVER": "x"}
    e = dds.ros_env(42, base=base)
    assert e["RMW_IMPLEMENTATION"] == "rmw_fastrtps_cpp" and e["ROS_DOMAIN_ID"] == "42"
    assert e["FASTDDS_DEFAULT_PROFILES_FILE"] == e["FASTRTPS_DEFAULT_PROFILES_FILE"] == \
        dds.profile_path()
    assert e["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
    assert e["AMENT_PREFIX_PATH"] == sys.prefix and e["PATH"] == "/bin"
    for k in ("ROS_LOCALHOST_ONLY", "ROS_STATIC_PEERS", "ROS_DISCOVERY_SERVER"):
        assert k not in e
    assert base["ROS_LOCALHOST_ONLY"] == "1"              # base not modified
    n = dds.ros_env(7, network=True, base=dict(e))
    assert n["FASTDDS_DEFAULT_PROFILES_FILE"] == n["FASTRTPS_DEFAULT_PROFILES_FILE"] == dds.network_profile_path()
    assert n["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET" and n["ROS_DOMAIN_ID"] == "7"
    with pytest.raises(ValueError):
        dds.ros_env(300)


def test_allocate_domain_id_exclusive(tmp_path):
    d = str(tmp_path / "locks")
    a = dds.allocate_domain_id(lock_dir=d, ids=range(1, 4))
    b = dds.allocate_domain_id(lock_dir=d, ids=range(1, 4))
    assert a.domain_id != b.domain_id and 1 <= a.domain_id <= 3
    # another process cannot take a held id
    code = ("import sys; from tow_msgs_py import dds; "
            f"l = dds.allocate_domain_id(lock_dir={d!r}, ids=range(1, 4)); print(l.domain_id)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert int(out) not in (a.domain_id, b.domain_id)
    c = dds.allocate_domain_id(lock_dir=d, ids=range(1, 4))
    with pytest.raises(RuntimeError):
        dds.allocate_domain_id(lock_dir=d, ids=range(1, 4))
    b.release()
    assert not b.held
    with dds.allocate_domain_id(lock_dir=d, ids=range(1, 4)) as again:
        assert again.domain_id == b.domain_id and int(again) == b.domain_id
    a.close(), c.close()
    assert dds.ros_env(c, base={})["ROS_DOMAIN_ID"] == str(c.domain_id)


def test_network_profile_is_the_shipped_one_without_its_transports_and_participant():
    """``ros_env(network=True)`` (a flight computer on another host): the participant gets Fast
    DDS's defaults (builtin transports on every interface, multicast discovery: what reaches
    another host), the data writers the shipped 50 ms heartbeat (the reliable repair of a
    dropped sample, as on loopback).  Derived from the one shipped file: only the two sections
    differ.  (Not run with DDS here: it would send discovery off loopback.)"""
    import xml.etree.ElementTree as ET
    ns = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    shipped = pathlib.Path(dds.profile_path()).read_text()
    path = dds.network_profile_path()
    text = pathlib.Path(path).read_text()
    assert text == dds.network_profile_text()
    root = ET.fromstring(text)
    assert root.find(".//f:participant", ns) is None and root.find(".//f:transport_descriptors", ns) is None
    assert "interfaceWhiteList" not in text and "useBuiltinTransports" not in text and "127.0.0.1" not in text
    assert text.startswith('<?xml version="1.0" encoding="UTF-8"?>\n<!--\n  tow-sil: Fast DDS profile of network-mode runs')
    writer = root.find(".//f:data_writer", ns)
    assert writer.get("is_default_profile") == "true"
    hb = writer.find("f:times/f:heartbeatPeriod", ns)
    assert int(hb.find("f:sec", ns).text) == 0 and int(hb.find("f:nanosec", ns).text) == 50_000_000
    # the same writer section, byte for byte, and nothing else in the profiles
    w0, w1 = shipped.index("<data_writer"), shipped.index("</data_writer>")
    assert shipped[w0:w1] in text
    assert [c.tag for c in root.find("f:profiles", ns)] == [f"{{{ns['f']}}}data_writer"]
    xsd = pathlib.Path(sys.prefix) / "share" / "fastRTPS_profiles.xsd"
    if shutil.which("xmllint") and xsd.exists():
        r = subprocess.run(["xmllint", "--noout", "--schema", str(xsd), path], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr

"""Private APIs of dependencies: only in tow_msgs_py/internals.py, checked against the pinned
versions.  These tests fail loudly on an upgrade of mcap or rclpy (requirements.txt and
internals.PINNED must move together, after re-checking the internals), and when a private name
appears anywhere else in src/."""
import re
from pathlib import Path

from tow_msgs_py import internals as I
from tow_msgs_py.bag import BagWriter

ROOT = Path(__file__).resolve().parents[1]
PRIVATE = re.compile(r"_Writer__|rclpy_implementation|_rclpy\.WaitSet|\.take_message\b|"
                     r"record_writer\._buffer|_rclpy_pybind11")


def _requirements() -> dict:
    out = {}
    for line in (ROOT / "requirements.txt").read_text().splitlines():
        m = re.match(r"^([A-Za-z0-9_.-]+)==([^\s;#]+)", line.strip())
        if m:
            out[m.group(1).lower()] = m.group(2)
    return out


def test_pinned_versions_are_requirements_and_installed():
    req = _requirements()
    for dist, ver in I.PINNED.items():
        assert req.get(dist) == ver, (
            f"requirements.txt pins {dist}=={req.get(dist)} but tow_msgs_py/internals.py was "
            f"checked against {ver}: re-check the private APIs there, then update PINNED")
    assert I.version_mismatches() == {}, (
        f"installed versions differ from tow_msgs_py.internals.PINNED: {I.version_mismatches()}")


def test_mcap_internals_exist_and_the_fast_path_is_on(tmp_path):
    w = BagWriter(str(tmp_path / "a.mcap"))
    try:
        fast = w._fast_path()
        assert fast, "mcap internals missing: BagWriter would fall back to add_message"
        cb, st, finalize, size = fast
        assert hasattr(I.mcap_chunk_buffer(cb), "tell") and callable(finalize) and size > 0
        assert hasattr(cb, "message_indices") and hasattr(st, "channel_message_counts")
    finally:
        w.close()


def test_rclpy_wait_set_internals_exist():
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    for name in ("clear_entities", "add_subscription", "wait"):
        assert hasattr(_rclpy.WaitSet, name), name
    assert hasattr(_rclpy.Subscription, "take_message")


def test_private_names_only_in_internals():
    hits = []
    for p in sorted((ROOT / "src").rglob("*.py")):
        if p.name == "internals.py":
            continue
        for i, line in enumerate(p.read_text().splitlines(), 1):
            if PRIVATE.search(line):
                hits.append(f"{p.relative_to(ROOT)}:{i}: {line.strip()}")
    assert not hits, "private dependency APIs outside tow_msgs_py/internals.py:\n" + "\n".join(hits)
    # the pattern does find them (this test can fail)
    assert PRIVATE.search((ROOT / "src/tow_msgs_py/tow_msgs_py/internals.py").read_text())

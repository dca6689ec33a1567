"""tow_sim.launch.remove_stale_shm: the sweep of /dev/shm at the start of every network run
removes the Fast DDS objects that no living process owns and are old enough, and nothing else.
Built on fake objects with names no Fast DDS process can have (the 16 hex digits of a segment
id from a random 'fe...' prefix, port numbers above 65535): an owned one (its lock held through
another open file description, which flock tells from ours), a young unowned one, an old
unowned segment and an old unowned port with its semaphore, and a file outside the pattern."""
import fcntl
import os
import secrets
import time

import pytest

from tow_sim.launch import SHM_DIR, remove_stale_shm

pytestmark = pytest.mark.skipif(not os.path.isdir(SHM_DIR), reason="no /dev/shm")


def _make(names, age_s):
    t = time.time() - age_s
    for n in names:
        path = os.path.join(SHM_DIR, n)
        with open(path, "wb") as fh:
            fh.write(b"\0" * (4096 if not n.endswith("_el") else 0))
        os.utime(path, (t, t))


def test_sweep_removes_old_unowned_objects_only():
    tag = secrets.token_hex(7)                         # 14 hex digits: 'fe' + 14 = 16
    seg_old, seg_owned, seg_young = (f"fastrtps_fe{tag[:-1]}{c}" for c in "abc")
    port_old = f"fastrtps_port9{int(tag[:8], 16) % 10 ** 5:05d}"   # 6 digits: above any real port
    other = f"fastrtpsX_{tag}_el"
    files = {seg_old: 30, seg_old + "_el": 30, seg_owned: 30, seg_owned + "_el": 30,
             seg_young: 0, seg_young + "_el": 0, port_old: 30, port_old + "_el": 30,
             f"sem.{port_old}_mutex": 30, other: 30}
    try:
        for n, age in files.items():
            _make([n], age)
        hold = os.open(os.path.join(SHM_DIR, seg_owned + "_el"), os.O_RDONLY)
        fcntl.flock(hold, fcntl.LOCK_EX)                # a living owner
        try:
            removed, freed = remove_stale_shm(min_age_s=10.0)
        finally:
            os.close(hold)
        exists = {n: os.path.exists(os.path.join(SHM_DIR, n)) for n in files}
        for n in (seg_old, seg_old + "_el", port_old, port_old + "_el", f"sem.{port_old}_mutex"):
            assert not exists[n] and n in removed, n
        for n in (seg_owned, seg_owned + "_el", seg_young, seg_young + "_el", other):
            assert exists[n] and n not in removed, n
        assert freed >= 2 * 4096                       # the two old objects' segment files
        # the owner gone, the old one goes at the next sweep; the young one once it is old enough
        removed, _ = remove_stale_shm(min_age_s=10.0)
        assert seg_owned in removed and seg_young not in removed
        _make([seg_young + "_el"], 30)
        removed, _ = remove_stale_shm(min_age_s=10.0)
        assert seg_young in removed
    finally:
        for n in files:
            try:
                os.remove(os.path.join(SHM_DIR, n))
            except FileNotFoundError:
                pass

"""tow_runtime.process.lock_memory: mlockall really locks the process (VmLck), or says why not."""
import subprocess
import sys

CHILD = """
import os
from tow_runtime import process as PR
before = PR.locked_kib(os.getpid())
why = PR.lock_memory()
after = PR.locked_kib(os.getpid())
junk = bytearray(8 << 20)          # mapped after the lock: MCL_FUTURE locks it too
later = PR.locked_kib(os.getpid())
print(before, after, later, why)
"""


def test_lock_memory_locks_current_and_future_pages_or_says_why():
    r = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    before, after, later, why = r.stdout.split(maxsplit=3)
    assert int(before) == 0
    if why.strip() == "None":
        assert int(after) > 1000                          # the interpreter's pages
        assert int(later) >= int(after) + 8 * 1024 - 64   # the 8 MiB mapped afterwards
    else:
        assert why.startswith("mlockall") and int(after) == 0


def test_locked_kib_of_a_missing_process_is_none():
    from tow_runtime import process as PR
    assert PR.locked_kib(2 ** 22 + 12345) is None

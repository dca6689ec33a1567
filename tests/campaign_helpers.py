"""Run functions for tests/test_campaign.py that cause the failures the campaign engine handles
(pickled by value into the Dask workers)."""
import os
import time

from tow_sim.campaign.runner import run_one

CRASH_INDEX = 1


def crash_one(task):
    """Run i, except that run CRASH_INDEX kills its worker process (as a segfault would)."""
    if task["index"] == CRASH_INDEX:
        os._exit(3)
    return run_one(task)


def crash_first(task):
    """Run i, except that run 0 kills its worker process."""
    if task["index"] == 0:
        os._exit(3)
    return run_one(task)


def hang_one(task):
    """Run CRASH_INDEX hangs where the per-tick wall-clock check cannot see it."""
    if task["index"] == CRASH_INDEX:
        time.sleep(3600)
    return run_one(task)

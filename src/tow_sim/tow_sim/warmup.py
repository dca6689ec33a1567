"""Fill the numba cache once (``python -m tow_sim.warmup``) so that the first test or node
process does not compile the kernels (~7 s) while a lockstep handshake waits on it; and
byte-compile tow-sil's own packages, so that every process reads their ``__pycache__`` also where
``PYTHONDONTWRITEBYTECODE`` is set (then Python never writes it: each process would compile the
~70 modules of a run from source again, ~0.14 s of its start-up; docs/performance.md, "Start-up").

Runs a few ticks of a closed-loop scenario headless in memory (no files) and exits 0."""
from __future__ import annotations

import os
import sys
import time


def warm() -> float:
    """Load (or compile into the cache) every numba kernel of a run; returns the seconds it took."""
    t0 = time.perf_counter()
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
    scen = os.path.join(root, "config", "scenarios", "case2_retrieval.yaml")
    from tow_sim.closedloop import ClosedLoop
    from tow_sim.core.config import load_scenario

    for path, ov in ((scen, ["sim.duration_s=0.1"]),
                     (os.path.join(root, "config", "scenarios", "free_flight_base.yaml"), ["sim.duration_s=0.1"])):
        if not os.path.exists(path):
            continue
        loop = ClosedLoop(load_scenario(path, ov))
        while not loop.done():
            loop.tick()
    # the compiled recorder (tow_msgs_py.fastcdr_block), into a throw-away buffer
    from tow_msgs_py import fastcdr_block as B
    from tow_sim.recording import slot_flags, flat_imap
    out = loop.plant.outputs()
    enc = B.TickEncoder(lambda topic: 1, out.n_masses)
    enc.encode(slot_flags(True, True, True, True)[0], 0, out.flat, flat_imap(out.n_masses),
               out.n_masses, B.np.zeros(len(B.MEAS)), B.np.zeros(3))
    return time.perf_counter() - t0


PACKAGES = ("tow_msgs_py", "tow_runtime", "tow_autopilot", "tow_sim")


def compile_sources() -> bool:
    """Byte-compile the four packages in place (compileall writes regardless of
    PYTHONDONTWRITEBYTECODE; a module edited later is recompiled in memory until the next warm-up:
    its cache file no longer matches the source's time stamp and size)."""
    import compileall
    import importlib.util

    ok = True
    for pkg in PACKAGES:
        spec = importlib.util.find_spec(pkg)
        if spec is None or not spec.submodule_search_locations:
            continue
        for d in spec.submodule_search_locations:
            ok = bool(compileall.compile_dir(d, quiet=1)) and ok
    return ok


def main() -> int:
    compile_sources()
    print(f"tow_sim.warmup: numba kernels ready in {warm():.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

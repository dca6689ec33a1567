"""``tow-sil``: one entry point, one module per subcommand in ``tow_sim.commands``.

Each command module defines ``NAME``, ``HELP``, ``add_arguments(parser)`` and
``run(args) -> int``.  Errors print one line and exit non-zero: 2 for bad input
(configuration, command line), 1 for a failed run.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys

# One BLAS thread, set before anything imports numpy (an explicit setting is kept). Our matrices
# are small (OpenBLAS runs such sizes on one thread anyway), but numpy's and scipy's
# OpenBLAS copies each start a thread pool at load, and its threads spin: ~0.3 s of CPU of a
# `tow-sil run` start-up on 2 cores (docs/performance.md, "Start-up"). The launcher passes it
# to the node processes (they inherit this environment); Dask's nanny sets the same for its
# workers (distributed.nanny.pre-spawn-environ).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

COMMANDS = ["run", "check", "test", "replay", "trim", "trim_table", "linearize", "margins", "report", "stability_boundary",
            "play", "demo", "campaign", "campaign_report"]


def _load(name):
    try:
        return importlib.import_module(f"tow_sim.commands.{name}")
    except ModuleNotFoundError as exc:
        if exc.name == f"tow_sim.commands.{name}":
            return None
        raise


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="tow-sil", description="Towed flight vehicle SIL bench "
                                 "(Cochran et al. 1992): plant, autopilot, SIL network, analysis.")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        mod = _load(name)
        if mod is None:
            continue
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return ap


def main(argv=None) -> int:
    from tow_runtime.config import ConfigError

    from tow_sim.commands._out import UsageError

    ap = build_parser()
    args = ap.parse_args(argv)
    if not getattr(args, "_run", None):
        ap.print_help()
        return 2
    try:
        return int(args._run(args) or 0)
    except ConfigError as exc:
        print(f"tow-sil: config error: {exc}", file=sys.stderr)
        return 2
    except UsageError as exc:
        print(f"tow-sil: {exc}", file=sys.stderr)
        return 2
    except FileNotFoundError as exc:
        print(f"tow-sil: {exc}", file=sys.stderr)
        return 2
    except (IsADirectoryError, NotADirectoryError, PermissionError) as exc:
        # an input path that is not a readable file (outputs are checked before any work)
        print(f"tow-sil: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("tow-sil: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # one line, no traceback, unless TOW_SIL_DEBUG is set
        import os
        if os.environ.get("TOW_SIL_DEBUG"):
            raise
        print(f"tow-sil: error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1


def entry() -> int:
    """The ``tow-sil`` program (console script and ``python -m tow_sim.cli``): :func:`main` in a
    process of its own, which may set process-wide things that an in-process caller of ``main``
    (a test) must not get.

    numba imports ``coverage``, when installed (colcon-core pulls it in), for its plugin that
    reports the lines of jitted functions to a *running* coverage measurement: ~30 ms of every
    start-up (docs/performance.md, "Start-up").  A process measured by coverage has imported it
    before (``coverage run``, the COVERAGE_PROCESS_START hook of coverage's .pth file): then it is
    left alone.  Otherwise nothing in tow-sil uses it, and None in sys.modules makes ``import
    coverage`` an ImportError, which numba takes as "not installed"."""
    if "coverage" not in sys.modules and not (os.environ.get("COVERAGE_PROCESS_START")
                                              or os.environ.get("COVERAGE_PROCESS_CONFIG")):
        sys.modules["coverage"] = None
    return main()


if __name__ == "__main__":
    sys.exit(entry())

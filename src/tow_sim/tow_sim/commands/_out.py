"""Output paths of the writer commands (run, report, trim-table, margins --plots,
stability-boundary, demo): checked before any work is done.

* an output that already holds the command's results is not replaced unless ``--overwrite``
  is given (``UsageError``: exit 2, one line);
* a directory that cannot be created or written (a read-only file system, no permission) is
  refused at once, before simulating, not after.
"""
from __future__ import annotations

import os
import tempfile

#: files that mark a directory as holding a run (tow-sil run), a report (tow-sil report)
RUN_FILES = ("summary.json", "run.mcap", "nodes.json")
REPORT_FILES = ("index.html", "report.json")


class UsageError(Exception):
    """Bad command-line input: ``tow-sil`` prints ``tow-sil: <message>`` and exits 2."""


def add_overwrite(p) -> None:
    p.add_argument("--overwrite", action="store_true",
                   help="replace what the output already holds (default: refuse, exit 2)")


def _writable(d: str, option: str, path: str) -> None:
    try:
        fd, probe = tempfile.mkstemp(dir=d, prefix=".tow-sil-write-test-")
        os.close(fd)
        os.remove(probe)
    except OSError as exc:
        raise UsageError(f"{option} {path}: cannot write there ({exc.strerror or exc})") from None


def out_dir(path: str, overwrite: bool, holds: tuple, what: str, option: str = "--out") -> list:
    """Make sure ``path`` is a writable directory that does not hold a ``what`` (one of the
    ``holds`` files) unless ``overwrite``; creates it.  With ``overwrite`` the ``holds`` files
    are removed (a failed new run must not leave the old summary looking like its result).
    Returns the names that were there."""
    if os.path.exists(path) and not os.path.isdir(path):
        raise UsageError(f"{option} {path}: exists and is not a directory")
    held = [h for h in holds if os.path.exists(os.path.join(path, h))]
    if held and not overwrite:
        raise UsageError(f"{option} {path} already holds a {what} ({', '.join(held)}); give "
                         f"--overwrite to replace it, or another directory")
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"{option} {path}: cannot create the directory "
                         f"({exc.strerror or exc})") from None
    _writable(path, option, path)
    for h in held:
        try:
            os.remove(os.path.join(path, h))
        except OSError as exc:
            raise UsageError(f"{option} {path}: cannot replace {h} ({exc.strerror or exc})") from None
    return held


def out_file(path: str, overwrite: bool, option: str = "--out") -> None:
    """Make sure ``path`` can be written and does not exist yet (unless ``overwrite``)."""
    if os.path.isdir(path):
        raise UsageError(f"{option} {path}: is a directory (give a file name)")
    if os.path.exists(path) and not overwrite:
        raise UsageError(f"{option} {path} already exists; give --overwrite to replace it, or "
                         f"another file name")
    d = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(d):
        raise UsageError(f"{option} {path}: no such directory {d}")
    _writable(d, option, path)


def check_fc_options(args, command: str) -> None:
    """``--autopilot external`` and ``--fc-cmd`` go together (tow-sil replay, tow-sil test)."""
    if args.autopilot == "external" and not args.fc_cmd:
        raise UsageError(f"{command}: --autopilot external needs --fc-cmd \"CMD\" (your flight computer)")
    if args.fc_cmd and args.autopilot != "external":
        raise UsageError(f"{command}: --fc-cmd needs --autopilot external")

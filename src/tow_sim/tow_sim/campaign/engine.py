"""Running a campaign on Dask: a ``LocalCluster`` of worker processes, or any cluster by address.

* One task per batch of runs (:func:`tow_sim.campaign.runner.run_batch` of ``run_one``; up to
  ``BATCH_MAX`` runs, fewer as the campaign nears its end: :func:`batch_size`), many runs per
  worker process: every worker warms the numba kernels once (:class:`tow_sim.campaign.plugin.WarmUp`,
  a worker plugin, also on a worker the nanny restarted) and then runs headless runs in-process.
  Each row comes back as a Dask event as soon as its run ends, not with the batch.
* Every finished row is appended to ``DIR/results.jsonl`` at once (flushed and fsynced), so a
  campaign killed at any point loses no finished run: ``--resume`` reads it and submits only the
  missing indices.  At the end ``DIR/results.parquet`` and ``DIR/results.csv`` are written from it
  (sorted by index), then ``DIR/campaign.html``.
* A run that raises, reaches its wall-clock limit or kills its worker is a row (status error /
  timeout / crash).  On our LocalCluster the scheduler gives a task that was running on a dying
  worker no second try (``allowed-failures: 0``) and hands a worker one task at a time
  (``worker-saturation: 1.0``); a batch whose worker dies keeps the rows it sent, its executing
  run is run again alone (the crash row if it kills that worker too) and its other runs are
  queued again, so a crash is charged to its own run only.  A run stuck past 2 x its limit + 10 s
  (in compiled code that the per-tick check cannot interrupt) has its worker restarted by a
  watchdog and becomes a timeout row.
* ``map_unordered`` is the engine's fan-out for other callers (``tow-sil stability-boundary``).
"""
from __future__ import annotations

import contextlib
import datetime as _dt
import json
import math
import os
import sys
import time

from .runner import STATUSES, plain_row, run_batch, run_dir_name, run_one
from .spec import Campaign

__all__ = ["cluster", "map_unordered", "run_campaign", "run_serial", "make_task", "read_journal",
           "write_tables", "CampaignError", "RESULTS_JSONL", "RESULTS_PARQUET", "RESULTS_CSV", "META_JSON"]

RESULTS_JSONL = "results.jsonl"
RESULTS_PARQUET = "results.parquet"
RESULTS_CSV = "results.csv"
META_JSON = "campaign.json"
#: the most runs in one Dask task (a batch is at most 1/(2 x threads) of the runs left: batch_size)
BATCH_MAX = 16


class CampaignError(RuntimeError):
    """A campaign that cannot start or go on (bad output directory, resume mismatch); exit 2."""


class NoWorkers(RuntimeError):
    """The cluster has had no worker for ``NO_WORKER_LIMIT_S`` with runs left (a nanny that could
    not restart its worker, a remote cluster scaled to zero): the campaign stops instead of
    waiting forever; the rows done stand and ``--resume`` runs the rest."""


#: how long the client waits for a worker while runs are left (s; a worker restart by the
#: watchdog or a nanny after a crash takes ~2-20 s on a loaded machine)
NO_WORKER_LIMIT_S = 120.0


# --------------------------------------------------------------------------- cluster
@contextlib.contextmanager
def cluster(workers: int | None = None, scheduler: str | None = None, warm: bool = True):
    """A connected ``distributed.Client``: to ``scheduler`` (``tcp://HOST:PORT``) if given, else to a
    new LocalCluster of ``workers`` processes (default: the cores) with one thread each, listening on
    127.0.0.1 only.  ``warm``: register the numba warm-up plugin."""
    import logging

    import dask
    from distributed import Client, LocalCluster

    os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(sys.prefix, "numba_cache"))
    os.environ.setdefault("MPLBACKEND", "Agg")
    if scheduler:
        try:
            client = Client(scheduler, timeout=os.environ.get("TOW_SIL_SCHEDULER_TIMEOUT", "20s"))
        except (OSError, TimeoutError, ValueError) as exc:
            raise CampaignError(f"cannot reach the Dask scheduler at {scheduler}: {type(exc).__name__}: {exc}") from None
        lc = None
    else:
        n = int(workers) if workers else (os.cpu_count() or 1)
        # the worker's statistical profiler keeps a call-tree history that grew the RSS by 32 MB
        # per 100 Case 1 runs (1.2 MB without it, bench_campaign): off.  Lighter background work
        # (an idle 2-worker cluster: 6.8 % of a core -> 1.2 %, docs/campaigns.md): the event
        # loops' health tick every 1 s (20 ms), the system monitor every 5 s (500 ms; it feeds the
        # dashboard, which we do not start), the memory limit checked every 1 s (100 ms), no work
        # stealing (the client hands each worker thread one task at a time: nothing to steal)
        with dask.config.set({"distributed.scheduler.allowed-failures": 0,
                              "distributed.scheduler.worker-saturation": 1.0,
                              "distributed.scheduler.work-stealing": False,
                              "distributed.worker.profile.enabled": False,
                              "distributed.worker.memory.monitor-interval": "1s",
                              "distributed.admin.tick.interval": "1s",
                              "distributed.admin.system-monitor.interval": "5s",
                              "distributed.worker.daemon": False}):
            lc = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                              dashboard_address=None, silence_logs=logging.ERROR)
            client = Client(lc)
    try:
        if warm:
            from .plugin import WarmUp

            client.register_plugin(WarmUp(), name=WarmUp.name)
        yield client
    finally:
        with contextlib.suppress(Exception):
            client.close()
        if lc is not None:
            with contextlib.suppress(Exception):
                lc.close()


def map_unordered(client, fn, items, key_prefix: str = "task"):
    """Yield (item index, result or exception) as tasks finish (a failed task yields its exception)."""
    from distributed import as_completed

    futs = {}
    for k, it in enumerate(items):
        f = client.submit(fn, it, pure=False, key=f"{key_prefix}-{k}-{os.getpid()}-{time.time_ns()}")
        futs[f] = k
    for f in as_completed(list(futs)):
        k = futs.pop(f)
        try:
            yield k, f.result()
        except Exception as exc:  # noqa: BLE001
            yield k, exc
        f.release()


# --------------------------------------------------------------------------- journal / tables
def read_journal(out_dir: str) -> dict:
    """{index: row} of DIR/results.jsonl (a truncated last line, from a kill mid-write, is skipped)."""
    rows = {}
    p = os.path.join(out_dir, RESULTS_JSONL)
    if not os.path.exists(p):
        return rows
    with open(p, encoding="utf-8") as fh:
        for line in fh:
            line = line.strip()
            if not line:
                continue
            try:
                r = json.loads(line)
            except json.JSONDecodeError:
                continue
            rows[int(r["index"])] = r
    return rows


def _column_order(rows: list[dict], camp_keys: list[str] | None) -> list[str]:
    head = ["index", "grid", "replicate", "seed"] + list(camp_keys or [])
    tail = ["status", "pass", "error", "sim_time_s", "wall_time_s", "run_wall_s", "eval_s", "worker", "rss_MB",
            "bag", "command"]
    seen = set(head) | set(tail)
    mid = []
    for r in rows:
        for k in r:
            if k not in seen:
                seen.add(k)
                mid.append(k)
    crit = [k for k in mid if k.startswith("expect.")]
    met = [k for k in mid if not k.startswith("expect.")]
    cols = head + met + crit + tail
    present = set().union(*[set(r) for r in rows]) if rows else set()
    return [c for c in cols if c in present or c in ("status", "error", "command")]


def write_tables(out_dir: str, rows: list[dict], param_keys: list[str] | None = None) -> list[str]:
    """DIR/results.parquet and DIR/results.csv from the rows (sorted by index); returns the columns."""
    import csv

    import pyarrow as pa
    import pyarrow.parquet as pq

    rows = sorted(rows, key=lambda r: r["index"])
    cols = _column_order(rows, param_keys)
    data = {c: [r.get(c) for r in rows] for c in cols}
    arrays = {}
    for c, vals in data.items():
        arrays[c] = _arrow_column(pa, vals)
    table = pa.table(arrays)
    tmp = os.path.join(out_dir, RESULTS_PARQUET + ".part")
    pq.write_table(table, tmp)
    os.replace(tmp, os.path.join(out_dir, RESULTS_PARQUET))
    tmp = os.path.join(out_dir, RESULTS_CSV + ".part")
    with open(tmp, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in rows:
            w.writerow([_csv(r.get(c)) for c in cols])
    os.replace(tmp, os.path.join(out_dir, RESULTS_CSV))
    return cols


def _arrow_column(pa, vals):
    kinds = {type(v) for v in vals if v is not None}
    if kinds and kinds <= {bool}:
        return pa.array(vals, pa.bool_())
    if kinds and kinds <= {int} and all(v is None or abs(v) < 2 ** 62 for v in vals):
        return pa.array(vals, pa.int64())
    if kinds and kinds <= {int, float}:
        return pa.array([None if v is None else float(v) for v in vals], pa.float64())
    if kinds and kinds <= {str}:
        return pa.array(vals, pa.string())
    return pa.array([None if v is None else (v if isinstance(v, str) else json.dumps(v)) for v in vals],
                    pa.string())


def _csv(v):
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return v if isinstance(v, str) else json.dumps(v)


# --------------------------------------------------------------------------- tasks
def make_task(camp: Campaign, i: int, out_dir: str) -> dict:
    p = camp.params(i)
    return {"index": i, "grid": p.grid, "replicate": p.replicate, "seed": p.seed, "values": p.values,
            "overrides": list(p.overrides), "base": os.path.abspath(camp.base_path),
            "out_dir": os.path.abspath(out_dir), "keep_bags": camp.cfg.keep_bags,
            "timeout_s": camp.cfg.timeout_s, "metrics": list(camp.cfg.metrics) or None,
            "name": camp.name}


def _finish_row(camp: Campaign, row: dict, out_dir: str) -> dict:
    p = camp.params(row["index"])
    row["command"] = camp.command(p, os.path.join(out_dir, "repro", run_dir_name(p.index)))
    row["pass"] = row.get("status") == "pass"
    return row


def _crash_row(camp: Campaign, task: dict, status: str, error: str) -> dict:
    row = {"index": task["index"], "grid": task["grid"], "replicate": task["replicate"], "seed": task["seed"],
           **task["values"], "status": status, "error": error, "sim_time_s": math.nan,
           "wall_time_s": math.nan, "run_wall_s": math.nan, "eval_s": math.nan, "worker": None,
           "rss_MB": math.nan}
    return row


class _Journal:
    def __init__(self, out_dir: str):
        self.fh = open(os.path.join(out_dir, RESULTS_JSONL), "a", encoding="utf-8")

    def add(self, row: dict) -> None:
        self.fh.write(json.dumps(plain_row(row)) + "\n")
        self.fh.flush()
        os.fsync(self.fh.fileno())

    def close(self):
        self.fh.close()


# --------------------------------------------------------------------------- progress
class Progress:
    """A tqdm bar (done, failed, rate, ETA) on a terminal, plain lines otherwise."""

    def __init__(self, total: int, name: str, enabled: bool = True, stream=None):
        self.total, self.name, self.stream = total, name, stream or sys.stderr
        self.done = self.bad = 0
        self.t0 = time.monotonic()
        self.last = 0.0
        self.enabled = enabled
        self.bar = None
        if enabled and total and getattr(self.stream, "isatty", lambda: False)():
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=name, unit="run", file=self.stream, dynamic_ncols=True)

    def update(self, row: dict) -> None:
        self.done += 1
        if row.get("status") != "pass":
            self.bad += 1
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.set_postfix_str(f"failed {self.bad}", refresh=False)
            self.bar.update(1)
            return
        now = time.monotonic()
        if self.done == self.total or now - self.last >= 10.0 or self.done == 1:
            self.last = now
            el = now - self.t0
            rate = self.done / el if el > 0 else math.nan
            eta = (self.total - self.done) / rate if rate > 0 else math.nan
            print(f"{self.name}: {self.done}/{self.total} done, {self.bad} failed, {rate:.2f} runs/s, "
                  f"ETA {eta:.0f} s", file=self.stream, flush=True)

    def close(self):
        if self.bar is not None:
            self.bar.close()


# --------------------------------------------------------------------------- campaign
def _prepare(camp: Campaign, out_dir: str, resume: bool) -> dict:
    os.makedirs(out_dir, exist_ok=True)
    meta_p = os.path.join(out_dir, META_JSON)
    fp = camp.fingerprint()
    done = read_journal(out_dir)
    if os.path.exists(meta_p):
        with open(meta_p, encoding="utf-8") as fh:
            meta = json.load(fh)
        if meta.get("fingerprint") != fp and (resume or done):
            raise CampaignError(f"{out_dir} holds results of another campaign or of another version of "
                                f"this one ({meta.get('file')}, fingerprint {meta.get('fingerprint')} != {fp}); "
                                "use another --out")
    if done and not resume:
        raise CampaignError(f"{out_dir} already holds {len(done)} result rows: --resume to complete them, "
                            "or another --out")
    meta = {"name": camp.name, "file": os.path.abspath(camp.path), "base": os.path.abspath(camp.base_path),
            "fingerprint": fp, "runs": len(camp), "grid_points": len(camp.grid), "replicates": camp.cfg.runs,
            "seed": camp.cfg.seed, "parameters": camp.parameter_keys, "sweep": list(camp.sweep),
            "dispersions": {k: _dist_text(d) for k, d in camp.dispersions.items()},
            "metrics": list(camp.cfg.metrics), "keep_bags": camp.cfg.keep_bags, "timeout_s": camp.cfg.timeout_s,
            "expect": [c.id for c in tuple(camp.base_cfg.expect) + tuple(camp.expect)], "set": camp.set_overrides,
            "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")}
    with open(meta_p + ".part", "w", encoding="utf-8") as fh:
        json.dump(meta, fh, indent=2, default=str)
    os.replace(meta_p + ".part", meta_p)
    return done


def _dist_text(d) -> str:
    parts = [f"{f}={getattr(d, f)!r}" for f in ("mean", "sd", "sd_rel", "low", "high", "rel", "values", "weights")
             if getattr(d, f) is not None]
    return f"{d.dist}({', '.join(parts)})"


def _todo(camp: Campaign, done: dict, limit: int | None) -> list[int]:
    todo = [i for i in range(len(camp)) if i not in done]
    return todo[:limit] if limit is not None else todo


def run_serial(camp: Campaign, out_dir: str, indices, run_fn=run_one, progress=None, journal=None) -> list[dict]:
    """The runs one after another in this process (no Dask): the reference and ``--workers 0``."""
    rows = []
    for i in indices:
        row = _finish_row(camp, run_fn(make_task(camp, i, out_dir)), out_dir)
        if journal is not None:
            journal.add(row)
        if progress is not None:
            progress.update(row)
        rows.append(row)
    return rows


def run_campaign(camp: Campaign, out_dir: str, workers: int | None = None, scheduler: str | None = None,
                 resume: bool = False, limit: int | None = None, progress: bool = True, run_fn=run_one,
                 watchdog_grace_s: float = 10.0, log=None, batch_max: int = BATCH_MAX) -> dict:
    """Run the missing rows of the campaign into ``out_dir``; returns a summary dict.

    ``workers=0`` runs in this process without Dask.  ``run_fn`` (tests) replaces the run;
    ``batch_max``: the most runs in one Dask task (:func:`batch_size`)."""
    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    done = _prepare(camp, out_dir, resume)
    todo = _todo(camp, done, limit)
    t0 = time.monotonic()
    pr = Progress(len(todo), camp.name, enabled=progress)
    journal = _Journal(out_dir)
    new_rows: list[dict] = []
    interrupted = None
    try:
        if not todo:
            pass
        elif workers == 0 and not scheduler:
            from tow_sim.warmup import warm

            warm()            # as a worker does: the kernels' compile time is not charged to run 0
            new_rows = run_serial(camp, out_dir, todo, run_fn, pr, journal)
        else:
            with cluster(workers, scheduler) as client:
                info = client.scheduler_info()
                nw = len(info.get("workers", {}))
                log(f"{camp.name}: {len(todo)} runs ({len(done)} already done) on "
                    f"{'scheduler ' + scheduler if scheduler else 'a local cluster'}, {nw} worker(s)")
                new_rows = _run_dask(client, camp, out_dir, todo, run_fn, pr, journal, watchdog_grace_s,
                                     batch_max)
    except KeyboardInterrupt:
        interrupted = "interrupted"
    except NoWorkers as exc:
        interrupted = str(exc)
        log(f"{camp.name}: {exc}; stopped (the rows done stand, --resume runs the rest)")
    finally:
        pr.close()
        journal.close()
    rows = read_journal(out_dir)
    cols = write_tables(out_dir, list(rows.values()), camp.parameter_keys) if rows else []
    counts = {s: 0 for s in STATUSES}
    for r in rows.values():
        counts[r.get("status", "error")] = counts.get(r.get("status", "error"), 0) + 1
    summary = {"name": camp.name, "runs": len(camp), "rows": len(rows), "ran_now": len(new_rows),
               "missing": len(camp) - len(rows), "counts": counts, "wall_s": time.monotonic() - t0,
               "columns": cols, "interrupted": interrupted}
    return summary


def _workers(client) -> tuple[int, int]:
    """(workers, threads) the scheduler knows now, from one request; (-1, 1) when it cannot be
    asked (not taken as "no worker"; one slot)."""
    try:
        ws = client.scheduler_info()["workers"]
    except Exception:  # noqa: BLE001
        return -1, 1
    return len(ws), max(1, sum(int(w.get("nthreads", 1)) for w in ws.values()))


def _threads(client) -> int:
    return _workers(client)[1]


def batch_size(left: int, slots: int, largest: int = BATCH_MAX) -> int:
    """Runs in the next task: guided self-scheduling, ceil(left / (2 x slots)) capped at
    ``largest``: large tasks while many runs are left (one Dask round trip for many runs), single
    runs at the end (the last tasks finish together)."""
    return max(1, min(int(largest), -(-int(left) // (2 * max(1, int(slots))))))


def _run_dask(client, camp, out_dir, todo, run_fn, pr, journal, grace_s, batch_max: int = BATCH_MAX,
              no_worker_limit_s: float | None = None) -> list[dict]:
    """Submit as many tasks as the cluster has threads, one more as each finishes: a worker holds
    only the task it executes (a crash or a restart by the watchdog touches no other task; the
    scheduler would otherwise assign a short campaign's tasks to the workers all at once).

    A task is a batch of runs (:func:`batch_size`, :func:`tow_sim.campaign.runner.run_batch`): the
    worker sends each row as a Dask event as soon as it exists and the client journals it at
    once.  When a batch's worker dies, its rows received so far stand; the run that was executing
    (the first without a row) is run again alone, and gets the crash row if it kills its worker
    again; the batch's other runs go back to the queue.  The watchdog times each run (the time
    since the batch's last row), so a stuck run is a timeout row whatever its batch.  A cluster
    without any worker for ``no_worker_limit_s`` (default NO_WORKER_LIMIT_S) raises
    :class:`NoWorkers` (seen: a one-worker LocalCluster whose nanny did not restart the worker
    at load 13-20 waited 25 minutes)."""
    import collections

    from distributed import as_completed

    tasks = {}
    token = f"{os.getpid()}-{time.time_ns()}"
    topic = f"tow-sil-rows-{token}"
    inbox: collections.deque = collections.deque()
    client.subscribe_topic(topic, lambda ev: inbox.append(ev[1]))
    queue = list(todo)
    queue.reverse()
    alone: list = []                 # runs to execute as a task of their own (after a crash)
    ac = as_completed()
    rows = []
    got: set = set()                 # indices with a row
    seen: dict = {}                  # key -> time of the last sign of progress while processing
    killed: set = set()
    hard = 2.0 * camp.cfg.timeout_s + grace_s
    last_poll = 0.0
    slots = _threads(client)
    limit = NO_WORKER_LIMIT_S if no_worker_limit_s is None else float(no_worker_limit_s)
    no_worker_since = None
    n_sub = 0
    task_of: dict = {}

    def add_row(row: dict, t: dict | None = None) -> None:
        i = row["index"]
        if i in got:
            return
        if "exception" in row and set(row) == {"index", "exception"}:
            row = _crash_row(camp, t if t is not None else make_task(camp, i, out_dir), "error", row["exception"])
        got.add(i)
        row = _finish_row(camp, row, out_dir)
        journal.add(row)
        pr.update(row)
        rows.append(row)

    def submit(idx: list) -> None:
        nonlocal n_sub
        ts = [make_task(camp, i, out_dir) for i in idx]
        n_sub += 1
        key = f"tow-runs-{idx[0]}-{len(idx)}-{n_sub}-{token}"
        f = client.submit(run_batch, ts, run_fn, topic, pure=False, key=key)
        tasks[f.key] = (ts, f)
        for i in idx:
            task_of[i] = f.key
        ac.add(f)

    def top_up():
        while (alone or queue) and len(tasks) < slots:
            if alone:
                submit([alone.pop()])
                continue
            k = batch_size(len(queue), slots, batch_max)
            submit([queue.pop() for _ in range(min(k, len(queue)))])

    def drain(ended: tuple | None = None) -> None:
        """Journal the rows that arrived as events (of the tasks in flight, and of ``ended``: the
        (key, tasks) of a batch whose worker just died)."""
        while inbox:
            row = inbox.popleft()
            if not isinstance(row, dict) or "index" not in row:
                continue
            key = task_of.get(row["index"])
            ts = tasks[key][0] if key in tasks else (ended[1] if ended and key == ended[0] else None)
            if ts is not None:
                t = next((x for x in ts if x["index"] == row["index"]), None)
                seen[key] = time.monotonic()
                add_row(dict(row), t)

    top_up()
    try:
        while tasks:
            batch = ac.next_batch(block=False) if ac.has_ready() else []
            if not batch:
                time.sleep(0.01)
            drain()
            for f in batch:
                ts, _ = tasks.pop(f.key)
                seen.pop(f.key, None)
                if f.status == "finished":
                    by_index = {t["index"]: t for t in ts}
                    for row in f.result():
                        add_row(row, by_index.get(row["index"]))
                    f.release()
                    continue
                if f.status == "cancelled":
                    # lost with the scheduler or cancelled by it: not the runs' doing, no row (--resume reruns them)
                    f.release()
                    continue
                drain((f.key, ts))                    # rows sent before the worker went
                exc = f.exception()
                name = type(exc).__name__
                left = [t for t in ts if t["index"] not in got]
                if not left:
                    f.release()
                    continue
                first, rest = left[0], left[1:]
                if f.key in killed:
                    add_row(_crash_row(camp, first, "timeout", f"stuck past {hard:.0f} s (2 x timeout_s + {grace_s:g} s): "
                                       "its worker was restarted"))
                elif name == "KilledWorker" and len(ts) > 1:
                    alone.append(first["index"])      # the run that was executing, once more on its own
                elif name == "KilledWorker":
                    add_row(_crash_row(camp, first, "crash", f"the worker process died running this run ({name}: {exc})"))
                else:
                    add_row(_crash_row(camp, first, "error", f"{name}: {exc}"))
                    for t in rest:
                        add_row(_crash_row(camp, t, "error", f"{name}: {exc}"))
                    rest = []
                queue.extend(t["index"] for t in reversed(rest))
                f.release()
            now = time.monotonic()
            if now - last_poll > 1.0:
                last_poll = now
                n_workers, slots = _workers(client)
                if n_workers == 0:
                    no_worker_since = now if no_worker_since is None else no_worker_since
                    if now - no_worker_since > limit:
                        drain()
                        raise NoWorkers(f"no Dask worker for {limit:g} s with {len(tasks) + len(queue) + len(alone)} "
                                        f"task(s) of runs left (the cluster lost its workers)")
                else:
                    no_worker_since = None
                try:
                    proc = client.processing()
                except Exception:  # noqa: BLE001
                    proc = {}
                current = set()
                for addr, keys in proc.items():
                    for k in keys:
                        current.add(k)
                        if k not in tasks:
                            continue
                        t_seen = seen.setdefault(k, now)
                        if now - t_seen > hard and k not in killed:
                            killed.add(k)
                            with contextlib.suppress(Exception):
                                client.restart_workers([addr], timeout=60)
                for k in list(seen):
                    if k not in current:
                        seen.pop(k)
            top_up()
    finally:
        with contextlib.suppress(Exception):
            client.unsubscribe_topic(topic)
    return rows

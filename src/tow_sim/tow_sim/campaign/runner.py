"""One campaign run inside a worker process: ``run_one(task) -> row`` (no Dask needed).

The run is the headless runner of ``tow-sil run --mode headless`` on the scenario loaded with the
run's ``--set`` overrides and ``--seed``, in this process (the numba kernels stay loaded between
runs).  Its metrics come from its bag, by the same code as ``tow-sil report``
(``analysis.run.load_run`` + ``analysis.runmetrics.run_metrics``), so the reproduction command
followed by a report gives the row's numbers.  Nothing a run does escapes as an exception: a
configuration error, an exception in the plant or the autopilot, a non-finite state (the plant
raises FloatingPointError) and the wall-clock limit are all a row with ``status`` and ``error``.
"""
from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
import time

__all__ = ["run_one", "run_batch", "STATUSES", "run_dir_name", "plain_row"]

#: pass: ran to the end, every criterion met; fail: ran to the end, a criterion failed;
#: error: the run raised (config, plant, autopilot, non-finite state) or its metrics could not be read;
#: timeout: the wall-clock limit stopped it; crash: its worker process died (or was killed) running it
STATUSES = ("pass", "fail", "error", "timeout", "crash")


def run_dir_name(index: int) -> str:
    return f"{index:06d}"


def _rss_mb() -> float:
    try:
        import psutil

        return psutil.Process().memory_info().rss / 2 ** 20
    except Exception:  # noqa: BLE001
        return math.nan


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return get_worker().address
    except Exception:  # noqa: BLE001 - not in a Dask worker (serial mode)
        return f"pid {os.getpid()}"


def _numeric(v):
    import numpy as np

    if isinstance(v, (bool, np.bool_)):
        return None
    if isinstance(v, (int, float, np.integer, np.floating)):
        return float(v)
    return None


def evaluate(bag_dir: str, metrics: list | None, cfg, overrides, recorded=None) -> tuple[dict, dict, object]:
    """(metric columns, criterion columns, Verdict or None) of the run in ``bag_dir``: the run
    metrics of ``tow-sil report`` and the verdict of ``tow-sil run``/``check`` on the scenario's
    criteria (``cfg.expect``: the scenario's and the campaign's), from one read of the bag, or of
    the messages the run kept in memory while writing it (``recorded``: ``run_headless``'s; the
    same bytes, the same values: tests/test_campaign_eval.py)."""
    from tow_sim.analysis.run import classify, load_run
    from tow_sim.analysis.runmetrics import run_metrics

    run = load_run(bag_dir, recorded=recorded)
    if run.read_error:
        raise RuntimeError(f"bag read stopped: {run.read_error}")
    ms = run_metrics(run, classify(run))
    cols = {}
    for m in ms:
        v = _numeric(m.value)
        if v is None:
            continue
        if metrics and m.key not in metrics:
            continue
        cols[m.key] = v
    for k in metrics or ():
        cols.setdefault(k, math.nan)          # does not apply to this run
    crit, verdict = {}, None
    if cfg.expect:
        from tow_sim.core.config import duration_overridden
        from tow_sim.verdict import verdict_of_run

        verdict = verdict_of_run(run, cfg.expect, t_end=cfg.sim.duration_s, label=cfg.name,
                                 skip_beyond=duration_overridden(overrides))
        for r in verdict.results:
            m = r.measured
            if isinstance(m, (list, tuple)):
                m = json.dumps([None if not isinstance(x, (int, float)) or not math.isfinite(x) else x for x in m])
            elif isinstance(m, (int, float)) and not isinstance(m, bool):
                m = float(m)
            else:
                m = None if m is None else str(m)
            crit[f"expect.{r.id}.measured"] = m
            crit[f"expect.{r.id}.margin"] = float(r.margin) if isinstance(r.margin, (int, float)) else math.nan
            crit[f"expect.{r.id}.pass"] = None if (r.error or r.skipped) else bool(r.passed)
    return cols, crit, verdict


def run_one(task: dict) -> dict:
    """Run one campaign task (a dict from ``engine.make_task``) and return its result row."""
    t0 = time.perf_counter()
    i = task["index"]
    row = {"index": i, "grid": task["grid"], "replicate": task["replicate"], "seed": task["seed"]}
    row.update(task["values"])
    row.update(status="error", error=None, sim_time_s=math.nan, wall_time_s=math.nan, run_wall_s=math.nan,
               eval_s=math.nan)
    keep = task["keep_bags"]
    out_root = task["out_dir"]
    final_dir = os.path.join(out_root, "runs", run_dir_name(i))
    work = final_dir if keep == "all" else tempfile.mkdtemp(prefix=f"tow-campaign-{i}-")
    kept = False
    try:
        from tow_runtime.config import ConfigError
        from tow_sim.core.config import load_scenario
        from tow_sim.headless import run_headless

        try:
            cfg = load_scenario(task["base"], list(task["overrides"]))
        except ConfigError as exc:
            row["error"] = f"ConfigError: {exc}"
            return row
        if keep == "all" and os.path.isdir(work):
            shutil.rmtree(work)
        t1 = time.perf_counter()
        mem: dict = {}
        s = run_headless(cfg, work, seed=task["seed"], progress=False, scenario_path=task["base"],
                         overrides=list(task["overrides"]), wall_limit_s=task["timeout_s"], recorded=mem)
        row["run_wall_s"] = time.perf_counter() - t1
        row["sim_time_s"] = s["sim_time_s"]
        if not s["ok"]:
            err = s.get("error") or "run failed"
            row["status"] = "timeout" if err.startswith("TimeoutError") else "error"
            row["error"] = err
        t2 = time.perf_counter()
        try:
            cols, crit, verdict = evaluate(work, task.get("metrics"), cfg, task["overrides"], mem.get("run"))
            row.update(cols)
            row.update(crit)
            if row["error"] is None:
                st = verdict.status if verdict is not None else "none"
                if st == "error":
                    row["error"] = "criteria not evaluated: " + "; ".join(
                        f"{r.id}: {r.error}" for r in verdict.errors())
                else:
                    row["status"] = "pass" if st in ("pass", "none") else "fail"
        except Exception as exc:  # noqa: BLE001 - the row says why
            if row["error"] is None:
                row["error"] = f"metrics: {type(exc).__name__}: {exc}"
        row["eval_s"] = time.perf_counter() - t2
        if keep == "all" or (keep == "failed" and row["status"] != "pass"):
            if work != final_dir:
                os.makedirs(os.path.dirname(final_dir), exist_ok=True)
                if os.path.isdir(final_dir):
                    shutil.rmtree(final_dir)
                shutil.move(work, final_dir)
            kept = True
            row["bag"] = os.path.join(final_dir, "run.mcap")
    except Exception as exc:  # noqa: BLE001 - never a lost run
        row["status"] = "error"
        row["error"] = f"{type(exc).__name__}: {exc}"
    finally:
        if not kept and work != final_dir:
            shutil.rmtree(work, ignore_errors=True)
        row["wall_time_s"] = time.perf_counter() - t0
        row["worker"] = _worker_name()
        row["rss_MB"] = _rss_mb()
    return row


def plain_row(row: dict) -> dict:
    """The row with numpy scalars as Python numbers (the same values: ``.item()``), for JSON and
    for a Dask event (msgpack)."""
    import numpy as np

    return {k: (v.item() if isinstance(v, np.generic) else v) for k, v in row.items()}


def run_batch(tasks: list, run_fn=run_one, topic: str | None = None) -> list:
    """Run several tasks one after another in this worker (one Dask task, one round trip for all).

    Each row is sent to the client as soon as it exists, as a Dask event on ``topic`` (the
    client journals it at once, as with one task per run); the list of all rows is the task's
    result as well, so a late or lost event loses nothing.  A ``run_fn`` that raises (``run_one``
    never does) gives ``{"index": i, "exception": "Name: message"}``, which the client makes an
    error row."""
    send = None
    if topic:
        try:
            from distributed import get_worker

            send = get_worker().log_event
        except Exception:  # noqa: BLE001 - not in a Dask worker: the result alone
            send = None
    rows = []
    for t in tasks:
        try:
            row = plain_row(run_fn(t))
        except Exception as exc:  # noqa: BLE001 - the client makes it a row
            row = {"index": t["index"], "exception": f"{type(exc).__name__}: {exc}"}
        rows.append(row)
        if send is not None:
            send(topic, row)
    return rows

"""Verdicts: pass/fail criteria (a scenario's ``expect:``) evaluated on a bag's signals.

Pure (no rclpy): ``signals`` (the catalogue, computed from the decoded topics of
:func:`tow_sim.analysis.run.load_run`), ``criteria`` (schema, evaluation, table).  Used by
``tow-sil check``, ``tow-sil run`` (summary.json ``verdict``) and ``tow-sil test``.
See :mod:`tow_sim.verdict.criteria` for the API and docs/verdict.md for the user's view.
"""
from .criteria import (COUNTER_TESTS, TESTS, Criterion, ExpectFile, Result, Settles, Verdict,
                       check_criteria, criterion_dict, evaluate, format_table, load_expect_file, parse_criteria)
from .signals import CATALOGUE, Counter, Signal, SignalMissing, Signals, signal_names

__all__ = ["COUNTER_TESTS", "TESTS", "Criterion", "ExpectFile", "Result", "Settles", "Verdict",
           "check_criteria", "criterion_dict", "evaluate", "format_table", "load_expect_file", "parse_criteria",
           "CATALOGUE", "Counter", "Signal", "SignalMissing", "Signals", "signal_names",
           "verdict_of_bag", "verdict_of_run", "topics_needed"]


def verdict_of_run(run, criteria, t_end: float | None = None, label: str = "",
                   skip_beyond: bool = False) -> Verdict:
    """Evaluate ``criteria`` on a loaded :class:`tow_sim.analysis.run.Run`; a summary.json next
    to the bag that says the run did not complete (``ok: false``) makes the verdict fail."""
    s = run.summary or {}
    run_error = None
    if s.get("ok") is False:
        run_error = str(s.get("error") or "summary.json: ok = false")
    return evaluate(criteria, Signals.from_run(run), t_end=t_end, label=label or run.label,
                    run_error=run_error, skip_beyond=skip_beyond)


def verdict_of_bag(bag: str, criteria, t_end: float | None = None, label: str = "",
                   skip_beyond: bool = False) -> Verdict:
    """Load ``bag`` (a run.mcap or run directory) and evaluate ``criteria`` on it."""
    from tow_sim.analysis.run import load_run
    return verdict_of_run(load_run(bag, topics=topics_needed(criteria)), criteria, t_end=t_end,
                          label=label, skip_beyond=skip_beyond)


def topics_needed(criteria) -> set:
    """The bag topics the criteria's signals read (/diagnostics always: the counters' fallback)."""
    from .signals import topics_for
    return topics_for({c.signal for c in criteria}) | {"/diagnostics"}

"""Pass/fail criteria (the ``expect:`` section) and their evaluation on decoded signals.

A criterion is ``{id, signal, from_s?, to_s?, <one test>, note?}``; its window is
[from_s, to_s] in simulation time (s), closed at both ends, by default the whole signal.  Tests
(``y`` = the samples of the signal in the window, all in the signal's unit):

================== ================================ ============================================
test               passes when                      measured / margin (> 0 = pass side)
================== ================================ ============================================
within: [lo, hi]   lo <= y <= hi for every sample   [min y, max y] / min(min y - lo, hi - max y)
max: x             max y <= x                       max y / x - max y
min: x             min y >= x                       min y / min y - x
final: [lo, hi]    lo <= y(last sample) <= hi       the last sample / distance to the nearer bound
rms_max: x         sqrt(mean y^2) <= x              the RMS / x - RMS
equals: x          counter == x (counters only)     the count / -|count - x|
settles: {target,  |y - target| <= tol from some    that time t_s (absolute, s; "never" if the
  tol, by_s}       t_s <= by_s to the window end    last sample is outside) / by_s - t_s (s)
overshoot_max_pct: step at from_s: 100 (max z - 1)  the overshoot (%) / x - overshoot
  x                <= x, z = (y - y0)/(y1 - y0)
rise_time_max_s: x 10-90 % rise time of z <= x      the rise time (s) / x - rise time
================== ================================ ============================================

For the step tests y0 = ``step_from`` or the mean of y over the 0.1 s before from_s (the value
at from_s if there is no sample there), y1 = ``step_to`` or the mean of the last 5 % of the
window; crossings are interpolated (:mod:`tow_sim.analysis.metrics`).  Counters
(:mod:`signals`, kind ``counter``) take no window and only ``equals``, ``max``, ``min``,
``within``.

Bad input is refused before anything runs, naming file, entry, key and value (the config
machinery of :mod:`tow_runtime.config`): unknown signal, not exactly one test, lo > hi,
from_s >= to_s, a window or by_s beyond ``sim.duration_s``, a duplicate id.  At evaluation, a
window without samples, a window outside the signal's time span, a signal that ends before the
run's end (a truncated bag) or a signal whose topic is absent is an *error* of that criterion
(not a failure): ``tow-sil check`` exits 2 on it.

API (pure: no rclpy; a campaign evaluates criteria on any run's bag)::

    from tow_sim.analysis.run import load_run
    from tow_sim.verdict import Signals, evaluate, parse_criteria
    crit = cfg.expect                                  # a scenario's, or parse_criteria([{...}])
    v = evaluate(crit, Signals.from_run(load_run(bag)), t_end=cfg.sim.duration_s)
    v.status            # "pass" | "fail" | "error" | "none" (no criteria)
    v.to_json()         # what verdict.json / summary.json "verdict" hold
    print(v.table())

``Signals.from_arrays({"phi_t_deg": (t, y), "failsafe_ticks": 0})`` evaluates on signals
computed elsewhere.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from tow_runtime.config import ConfigError, Tree, build, spec

from . import signals as S

__all__ = ["Settles", "Criterion", "ExpectFile", "TESTS", "COUNTER_TESTS", "Result", "Verdict",
           "evaluate", "parse_criteria", "check_criteria", "load_expect_file", "criterion_dict"]

TESTS = ("within", "max", "min", "final", "rms_max", "equals", "settles", "overshoot_max_pct",
         "rise_time_max_s")
COUNTER_TESTS = ("equals", "max", "min", "within")
STEP_TESTS = ("overshoot_max_pct", "rise_time_max_s")
_ID = re.compile(r"^[A-Za-z0-9_.\-]+$")
_EPS = 1e-9


@dataclass(frozen=True, kw_only=True)
class Settles:
    target: float = spec(doc="value the signal settles to (signal's unit)")
    tol: float = spec(gt=0.0, doc="half-width of the band around target (signal's unit)")
    by_s: float = spec(ge=0.0, doc="the signal is inside the band from this time (s) at the latest, to the window end")


@dataclass(frozen=True, kw_only=True)
class Criterion:
    id: str = spec(doc="name of the criterion, unique in its list (letters, digits, _ . -)")
    signal: str = spec(doc="a signal of the catalogue (tow_sim.verdict.signals, docs/verdict.md)")
    from_s: Optional[float] = spec(None, ge=0.0, doc="window start (s, simulation time); default the signal's start")
    to_s: Optional[float] = spec(None, ge=0.0, doc="window end (s); default the signal's end")
    within: Optional[tuple[float, ...]] = spec(None, length=2, doc="[lo, hi]: every sample in the window inside")
    max: Optional[float] = spec(None, doc="largest sample allowed")
    min: Optional[float] = spec(None, doc="smallest sample allowed")
    final: Optional[tuple[float, ...]] = spec(None, length=2, doc="[lo, hi] for the last sample of the window")
    rms_max: Optional[float] = spec(None, ge=0.0, doc="largest RMS allowed over the window")
    equals: Optional[float] = spec(None, doc="counters: the exact count")
    settles: Optional[Settles] = spec(None, doc="{target, tol, by_s}")
    overshoot_max_pct: Optional[float] = spec(None, ge=0.0, doc="largest step overshoot (%), step at from_s")
    rise_time_max_s: Optional[float] = spec(None, gt=0.0, doc="largest 10-90 % rise time (s), step at from_s")
    step_from: Optional[float] = spec(None, doc="step tests: initial value y0 (default: mean over 0.1 s before from_s)")
    step_to: Optional[float] = spec(None, doc="step tests: final value y1 (default: mean of the last 5 % of the window)")
    note: str = spec("", doc="free text (the paper's statement it checks...)")

    @property
    def test(self) -> str:
        return next(t for t in TESTS if getattr(self, t) is not None)

    @property
    def bound(self):
        v = getattr(self, self.test)
        if isinstance(v, Settles):
            return {"target": v.target, "tol": v.tol, "by_s": v.by_s}
        if isinstance(v, tuple):
            return list(v)
        return v

    def validate(self):
        if not _ID.match(self.id):
            raise ValueError(f"id: must be letters, digits, _ . - ({self.id!r})")
        spec_ = S.CATALOGUE.get(self.signal)
        if spec_ is None:
            raise ValueError(f"signal: unknown signal, the catalogue has {', '.join(S.CATALOGUE)} ({self.signal!r})")
        given = [t for t in TESTS if getattr(self, t) is not None]
        if not given:
            raise ValueError(f"a criterion needs exactly one test of {', '.join(TESTS)} (none given)")
        if len(given) > 1:
            raise ValueError(f"{given[1]}: one test per criterion, this one also has {given[0]} "
                             f"({getattr(self, given[1])!r})")
        test = given[0]
        for k in ("within", "final"):
            v = getattr(self, k)
            if v is not None and v[0] > v[1]:
                raise ValueError(f"{k}: lo > hi ({list(v)})")
        if self.from_s is not None and self.to_s is not None and not self.to_s > self.from_s:
            raise ValueError(f"to_s: must be > from_s = {self.from_s} ({self.to_s})")
        if spec_.kind == "counter":
            for k in ("from_s", "to_s"):
                if getattr(self, k) is not None:
                    raise ValueError(f"{k}: {self.signal} is a counter of the whole run, it has no window ({getattr(self, k)})")
            if test not in COUNTER_TESTS:
                raise ValueError(f"{test}: not a test for the counter {self.signal} (use {', '.join(COUNTER_TESTS)}) "
                                 f"({getattr(self, test)!r})")
        elif test == "equals":
            raise ValueError(f"equals: only for counters; {self.signal} is a series, use within ({self.equals})")
        if test == "settles":
            b = self.settles.by_s
            if (self.from_s is not None and b < self.from_s) or (self.to_s is not None and b > self.to_s):
                raise ValueError(f"settles.by_s: outside the window [{self.from_s}, {self.to_s}] ({b})")
        for k in ("step_from", "step_to"):
            if getattr(self, k) is not None and test not in STEP_TESTS:
                raise ValueError(f"{k}: only with {' or '.join(STEP_TESTS)} ({getattr(self, k)})")
        if test in STEP_TESTS and self.from_s is None:
            raise ValueError(f"from_s: {test} needs from_s, the time of the step (None)")
        if self.step_from is not None and self.step_to is not None and self.step_from == self.step_to:
            raise ValueError(f"step_to: equals step_from, no step ({self.step_to})")


def check_criteria(criteria, duration_s: float | None = None, prefix: str = "expect", start: int = 0):
    """Cross-entry checks (``ValueError('<prefix>[i].key: problem (value)')``, the validate()
    convention): unique ids; windows and by_s inside [0, duration_s].  ``start`` numbers the
    entries (a suite case's criteria follow its scenario's)."""
    seen = {}
    for i, c in enumerate(criteria):
        if c.id in seen:
            raise ValueError(f"{prefix}[{i + start}].id: duplicate id, also {prefix}[{seen[c.id] + start}] ({c.id!r})")
        seen[c.id] = i
        if duration_s is None:
            continue
        for k in ("from_s", "to_s"):
            v = getattr(c, k)
            if v is not None and v > duration_s + _EPS:
                raise ValueError(f"{prefix}[{i + start}].{k}: beyond sim.duration_s = {duration_s} ({v})")
        if c.from_s is not None and c.to_s is None and not c.from_s < duration_s:
            raise ValueError(f"{prefix}[{i + start}].from_s: not before sim.duration_s = {duration_s} ({c.from_s})")
        if c.settles is not None and c.settles.by_s > duration_s + _EPS:
            raise ValueError(f"{prefix}[{i + start}].settles.by_s: beyond sim.duration_s = {duration_s} ({c.settles.by_s})")


@dataclass(frozen=True, kw_only=True)
class ExpectFile:
    """A file of criteria for ``tow-sil check --expect FILE``: ``expect: [...]``."""
    expect: tuple[Criterion, ...] = spec(doc="the criteria")
    description: str = spec("", doc="free text")

    def validate(self):
        check_criteria(self.expect)


def criterion_dict(c: Criterion) -> dict:
    """A criterion as the plain mapping of its YAML entry (unset keys left out): what
    ``--set expect=[...]`` takes back (tow-sil test, campaigns)."""
    from tow_runtime.config import to_dict
    return {k: v for k, v in to_dict(c).items() if v is not None and not (k == "note" and v == "")}


def parse_criteria(items, origin: str = "<criteria>", duration_s: float | None = None) -> tuple:
    """Criteria from plain dicts (as in YAML), validated like a scenario's ``expect:``
    (:class:`ConfigError` naming ``origin``, ``expect[i].key`` and the value)."""
    tree = Tree({"expect": list(items)}, {}, origin)
    return _within_run(build(ExpectFile, tree).expect, duration_s, origin)


def load_expect_file(path: str, duration_s: float | None = None) -> tuple:
    from tow_runtime.config import load_config
    return _within_run(load_config(ExpectFile, path).expect, duration_s, path)


def _within_run(crit: tuple, duration_s: float | None, origin: str) -> tuple:
    """``crit`` checked against a run of ``duration_s`` (None: not checked); a window beyond
    the run is a :class:`ConfigError` naming ``origin`` and ``expect[i].key``."""
    if duration_s is not None:
        try:
            check_criteria(crit, duration_s)
        except ValueError as exc:
            key, _, rest = str(exc).partition(": ")
            raise ConfigError(origin, key, rest) from None
    return crit


# ------------------------------------------------------------------ evaluation
@dataclass
class Result:
    id: str
    signal: str
    unit: str
    test: str
    bound: object
    window_s: list | None          # [first, last] sample time in the window; None for counters
    measured: object               # float, [min, max] (within) or None ("never", error)
    measured_unit: str
    passed: bool
    margin: float | None
    detail: str = ""
    source: str = ""
    note: str = ""
    error: str | None = None       # bad input (missing topic, empty window): not a failure
    skipped: str | None = None     # not evaluated: its window lies beyond a shortened run's end

    def to_json(self) -> dict:
        d = dict(self.__dict__)
        for k in ("margin", "measured"):
            v = d[k]
            if isinstance(v, float) and not math.isfinite(v):
                d[k] = None
        return d


@dataclass
class Verdict:
    """The results of one run's criteria.  ``run_error``: the run did not complete (its
    summary.json says so): the verdict is then never "pass" (a run that did not finish is not ok)."""
    results: list = field(default_factory=list)
    label: str = ""
    run_error: str | None = None

    @property
    def status(self) -> str:
        if any(r.error for r in self.results):
            return "error"
        if self.run_error:
            return "fail"
        if not [r for r in self.results if not r.skipped]:
            return "none"
        return "pass" if all(r.passed for r in self.results) else "fail"

    @property
    def passed(self) -> bool:
        return self.status in ("pass", "none")

    def failed(self) -> list:
        return [r for r in self.results if not r.passed and not r.error and not r.skipped]

    def errors(self) -> list:
        return [r for r in self.results if r.error]

    def to_json(self) -> dict:
        return {"status": self.status, "n_criteria": len(self.results),
                "n_passed": sum(r.passed and not r.skipped for r in self.results),
                "n_failed": len(self.failed()), "n_errors": len(self.errors()),
                "n_skipped": sum(bool(r.skipped) for r in self.results),
                "run_error": self.run_error,
                "label": self.label, "criteria": [r.to_json() for r in self.results]}

    def table(self) -> str:
        return format_table(self.results)

    def summary_line(self) -> str:
        j = self.to_json()
        s = f"verdict: {self.status.upper()} ({j['n_passed']}/{j['n_criteria']} criteria passed"
        if j["n_skipped"]:
            s += f", {j['n_skipped']} skipped (beyond the shortened run)"
        if j["n_errors"]:
            s += f", {j['n_errors']} not evaluated"
        s += ")"
        if self.run_error:
            s += f"; the run did not complete: {self.run_error}"
        return s


def fmt_value(x) -> str:
    if x is None:
        return "never"
    if isinstance(x, (list, tuple)):
        return " .. ".join(fmt_value(v) for v in x)
    if isinstance(x, dict):
        return f"{fmt_value(x['target'])} +- {fmt_value(x['tol'])} by {fmt_value(x['by_s'])} s"
    if isinstance(x, (int, np.integer)) and not isinstance(x, bool):
        return str(int(x))
    x = float(x)
    if not math.isfinite(x):
        return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
    if x == int(x) and abs(x) < 1e6:
        return str(int(x))
    return f"{x:.5g}"


BOUND_TEXT = {"within": "in {}", "max": "<= {}", "min": ">= {}", "final": "final in {}",
               "rms_max": "rms <= {}", "equals": "== {}", "settles": "settles {}",
               "overshoot_max_pct": "overshoot <= {} %", "rise_time_max_s": "rise <= {} s"}


def format_table(results) -> str:
    rows = [("id", "signal", "window [s]", "measured", "bound", "result", "margin")]
    for r in results:
        win = "run" if r.window_s is None else f"{fmt_value(r.window_s[0])}-{fmt_value(r.window_s[1])}"
        meas = "-" if (r.error or r.skipped) else fmt_value(r.measured)
        if not r.error and r.measured_unit and r.measured is not None:
            meas += f" {r.measured_unit}"
        res = "ERROR" if r.error else ("skip" if r.skipped else ("pass" if r.passed else "FAIL"))
        margin = "-" if r.margin is None or r.error else f"{'+' if r.margin >= 0 else ''}{fmt_value(r.margin)}"
        rows.append((r.id, r.signal, win, meas, BOUND_TEXT[r.test].format(fmt_value(r.bound)), res, margin))
    w = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(w[i]) for i, c in enumerate(row)).rstrip() for row in rows]
    lines.insert(1, "  ".join("-" * x for x in w))
    for r in results:
        if r.error:
            lines.append(f"  {r.id}: {r.error}")
        elif r.skipped:
            lines.append(f"  {r.id}: skipped, {r.skipped}")
    return "\n".join(lines)


class _Bad(Exception):
    pass


def _window(c: Criterion, sig: S.Signal, t_end: float | None):
    t, y = sig.t, sig.y
    if t.size > 1 and np.any(np.diff(t) <= 0):
        t, idx = np.unique(t[::-1], return_index=True)      # duplicate stamps: keep the last
        y = sig.y[::-1][idx]
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    tol = max(1.5 * dt, 1e-6)
    a = t[0] if c.from_s is None else c.from_s
    b = t[-1] if c.to_s is None else c.to_s
    if c.to_s is not None and c.to_s > t[-1] + tol:
        raise _Bad(f"the window ends at {fmt_value(c.to_s)} s, after the signal ({fmt_value(t[-1])} s: bag "
                   f"too short or truncated)")
    if c.from_s is not None and c.from_s > t[-1] + tol:
        raise _Bad(f"the window starts at {fmt_value(c.from_s)} s, after the signal ends ({fmt_value(t[-1])} s: "
                   f"bag too short or truncated)")
    if c.from_s is not None and c.from_s < t[0] - tol:
        raise _Bad(f"the window starts at {fmt_value(c.from_s)} s, before the signal ({fmt_value(t[0])} s)")
    if t_end is not None and t[-1] < t_end - tol:
        raise _Bad(f"the signal ends at {fmt_value(t[-1])} s, before the end of the run ({fmt_value(t_end)} s): "
                   f"truncated bag or a run that stopped early")
    sel = (t >= a - _EPS) & (t <= b + _EPS)
    if not np.any(sel):
        raise _Bad(f"no samples in the window [{fmt_value(a)}, {fmt_value(b)}] s (the signal has samples "
                   f"{fmt_value(t[0])}-{fmt_value(t[-1])} s)")
    if not np.all(np.isfinite(y[sel])):
        k = int(np.argmax(~np.isfinite(y[sel])))
        raise _Bad(f"non-finite sample at t = {fmt_value(t[sel][k])} s")
    return t, y, sel, a, b


def _eval_one(c: Criterion, signals: S.Signals, t_end: float | None) -> Result:
    from ..analysis import metrics as M

    spec_ = S.CATALOGUE[c.signal]
    test, bound = c.test, c.bound
    res = Result(id=c.id, signal=c.signal, unit=spec_.unit, test=test, bound=bound, window_s=None,
                 measured=None, measured_unit=spec_.unit, passed=False, margin=None, note=c.note,
                 source=spec_.source)
    try:
        sig = signals.get(c.signal)
    except S.SignalMissing as exc:
        res.error = f"{c.signal}: {exc}"
        return res
    res.source = sig.source
    if isinstance(sig, S.Counter):
        v = sig.value
        res.measured = v
        if test == "equals":
            res.passed, res.margin = v == bound, -abs(v - bound)
        elif test == "max":
            res.passed, res.margin = v <= bound, bound - v
        elif test == "min":
            res.passed, res.margin = v >= bound, v - bound
        else:
            lo, hi = bound
            res.passed, res.margin = lo <= v <= hi, min(v - lo, hi - v)
        return res
    try:
        t, y, sel, a, b = _window(c, sig, t_end)
    except _Bad as exc:
        res.error = str(exc)
        return res
    tw, yw = t[sel], y[sel]
    res.window_s = [float(tw[0]), float(tw[-1])]
    if test == "within":
        lo, hi = bound
        res.measured = [float(yw.min()), float(yw.max())]
        res.margin = min(res.measured[0] - lo, hi - res.measured[1])
        res.passed = res.margin >= 0
        bad = (yw < lo) | (yw > hi)
        if bad.any():
            k = int(np.argmax(bad))
            res.detail = f"first outside at t = {fmt_value(tw[k])} s ({fmt_value(yw[k])} {spec_.unit}), {int(bad.sum())} samples outside"
    elif test in ("max", "min"):
        k = int(np.argmax(yw) if test == "max" else np.argmin(yw))
        res.measured = float(yw[k])
        res.margin = bound - res.measured if test == "max" else res.measured - bound
        res.passed = res.margin >= 0
        res.detail = f"{test} at t = {fmt_value(tw[k])} s"
    elif test == "final":
        lo, hi = bound
        res.measured = float(yw[-1])
        res.margin = min(res.measured - lo, hi - res.measured)
        res.passed = res.margin >= 0
        res.detail = f"last sample at t = {fmt_value(tw[-1])} s"
    elif test == "rms_max":
        res.measured = float(np.sqrt(np.mean(yw * yw)))
        res.margin = bound - res.measured
        res.passed = res.margin >= 0
    elif test == "settles":
        st = c.settles
        res.measured_unit = "s"
        ts = M.settling_time(tw, yw, st.target, st.tol, t0=float(a))
        if math.isnan(ts):
            res.detail = f"last sample {fmt_value(yw[-1])} {spec_.unit} is outside {fmt_value(st.target)} +- {fmt_value(st.tol)}"
        else:
            res.measured = float(a) + ts
            res.margin = st.by_s - res.measured
            res.passed = res.margin >= -_EPS
    else:                                                  # step tests
        before = t <= b + _EPS
        y0 = c.step_from if c.step_from is not None else M.value_before(t[before], y[before], float(a))
        y1 = c.step_to if c.step_to is not None else M.final_value(tw, yw)
        sm = M.step_metrics(tw, yw, float(a), y0=y0, y_final=y1)
        res.detail = f"step {fmt_value(y0)} -> {fmt_value(y1)} {spec_.unit} at {fmt_value(a)} s"
        if test == "overshoot_max_pct":
            res.measured_unit = "%"
            v = 100.0 * sm.overshoot
        else:
            res.measured_unit = "s"
            v = sm.rise_time
        if math.isfinite(v):
            res.measured = float(v)
            res.margin = bound - res.measured
            res.passed = res.margin >= 0
        else:
            res.detail += ": no step response (zero step, or z never reaches 0.9)"
    return res


def _beyond(c: Criterion, t_end: float) -> bool:
    ends = [c.to_s, c.settles.by_s if c.settles is not None else None]
    return ((c.from_s is not None and c.from_s >= t_end - _EPS)
            or any(x is not None and x > t_end + _EPS for x in ends))


def evaluate(criteria, signals: S.Signals, t_end: float | None = None, label: str = "",
             run_error: str | None = None, skip_beyond: bool = False) -> Verdict:
    """Evaluate ``criteria`` (Criterion objects, e.g. a scenario's ``expect``) on ``signals``.

    ``t_end``: the simulated end of the run (``sim.duration_s``); a series ending earlier is an
    error of its criteria (truncated bag).  ``run_error``: why the run did not complete (then
    the verdict cannot pass).  Never raises for data problems: each criterion gets a
    :class:`Result` (``error`` set when it could not be evaluated).  ``skip_beyond`` (a run
    shortened with ``--set sim.duration_s``): criteria whose window or by_s lies beyond ``t_end``
    are skipped (``skipped`` says why) instead of being errors."""
    v = Verdict(label=label or signals.label, run_error=run_error)
    for c in criteria:
        if skip_beyond and t_end is not None and _beyond(c, t_end):
            spec_ = S.CATALOGUE[c.signal]
            v.results.append(Result(id=c.id, signal=c.signal, unit=spec_.unit, test=c.test, bound=c.bound,
                                    window_s=None, measured=None, measured_unit=spec_.unit, passed=True,
                                    margin=None, note=c.note, source=spec_.source,
                                    skipped=f"its window ends after the run's end {fmt_value(t_end)} s "
                                            f"(sim.duration_s changed by --set)"))
            continue
        v.results.append(_eval_one(c, signals, t_end))
    return v

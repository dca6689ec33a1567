"""Campaign files: schema, validation, and the parameters of run i (pure: no Dask, no I/O but reading
the campaign and scenario files).

A campaign file (YAML, validated like a scenario: unknown keys, wrong types, NaN and out-of-range
values fail with one line naming the file, the key and the value)::

    name: case1_dispersion
    base: ../scenarios/case1_lateral_maneuver.yaml   # relative to this file
    set: {sim.duration_s: 20.0}                       # fixed overrides (as --set)
    runs: 100
    seed: 1
    dispersions:                                      # any scenario key, list elements as key[i]
      vehicle.mass_kg: {dist: normal, sd_rel: 0.03}   # mean: the base value unless given
      vehicle.inertia_kg_m2[0]: {dist: uniform, rel: 0.1}
      flow.wind_ned_mps[1]: {dist: truncnormal, mean: 0.0, sd: 2.0, low: -5.0, high: 5.0}
      sim.integrator: {dist: choice, values: [rk4, euler]}
    sweep: {cable.length_m: [20, 50, 100]}            # full grid, crossed with runs
    expect: [...]                                     # criteria (tow_sim.verdict), added to the scenario's
    metrics: [phi_t_within_s, peak_tension_tug_N]     # run metrics (analysis.runmetrics.METRIC_KEYS)
    keep_bags: failed                                 # none | failed | all
    timeout_s: 120                                    # wall-clock limit of one run

Run numbering: the grid of the sweep (keys in file order, the last one fastest) has G points;
run i is grid point g = i // runs, replicate r = i % runs; there are G x runs runs.  Run i's
dispersed values and seed are drawn from (seed, r) alone, each key from its own stream
(``numpy.random.SeedSequence(seed, spawn_key=(r, 1, crc32(key)))``; the run's seed from
``spawn_key=(r, 0)``): any subset of runs can be rerun or resumed identically, adding a
dispersion does not change the draws of the others, and every grid point of a sweep sees the
same dispersed vehicles and sensor noise (common random numbers: the sweep's effect is not
mixed with sampling noise).  Every distribution is sampled by its inverse CDF from one uniform
number, so a draw does not depend on how a numpy version generates normals.
"""
from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import os
import re
import zlib
from dataclasses import dataclass
from typing import Any, Literal, Optional

import numpy as np
import yaml

from tow_runtime.config import ConfigError, build_section, build, load_yaml_tree, spec, split_key

__all__ = ["Distribution", "CampaignConfig", "Campaign", "RunParams", "load_campaign", "format_value",
           "shell_command"]


@dataclass(frozen=True, kw_only=True)
class Distribution:
    dist: Literal["normal", "uniform", "truncnormal", "choice"] = spec(doc="distribution family")
    mean: Optional[float] = spec(None, doc="normal/truncnormal: mean (default: the base scenario's value)")
    sd: Optional[float] = spec(None, gt=0.0, doc="normal/truncnormal: standard deviation (units of the key)")
    sd_rel: Optional[float] = spec(None, gt=0.0, doc="normal/truncnormal: standard deviation relative to |mean|")
    low: Optional[float] = spec(None, doc="uniform: lower bound; truncnormal: lower truncation")
    high: Optional[float] = spec(None, doc="uniform: upper bound; truncnormal: upper truncation")
    rel: Optional[float] = spec(None, gt=0.0, doc="uniform: base value x (1 -+ rel)")
    values: Optional[tuple[Any, ...]] = spec(None, min_length=1, doc="choice: the values")
    weights: Optional[tuple[float, ...]] = spec(None, ge=0.0, doc="choice: relative weights (default equal)")

    def validate(self):
        given = {f.name for f in dataclasses.fields(self) if f.name != "dist" and getattr(self, f.name) is not None}
        allowed = {"normal": {"mean", "sd", "sd_rel"}, "uniform": {"low", "high", "rel"},
                   "truncnormal": {"mean", "sd", "sd_rel", "low", "high"},
                   "choice": {"values", "weights"}}[self.dist]
        extra = sorted(given - allowed)
        if extra:
            raise ValueError(f"{extra[0]}: not a parameter of {self.dist} (allowed: {', '.join(sorted(allowed))}) "
                             f"({getattr(self, extra[0])!r})")
        if self.dist in ("normal", "truncnormal") and (self.sd is None) == (self.sd_rel is None):
            raise ValueError(f"sd: {self.dist} needs exactly one of sd or sd_rel ({self.sd!r})")
        if self.dist == "uniform":
            if self.rel is not None and (self.low is not None or self.high is not None):
                raise ValueError(f"rel: uniform takes either rel or low/high ({self.rel!r})")
            if self.rel is None and (self.low is None or self.high is None):
                raise ValueError(f"low: uniform needs low and high, or rel ({self.low!r})")
        if self.low is not None and self.high is not None and not self.low < self.high:
            raise ValueError(f"high: must be > low ({self.high!r})")
        if self.dist == "truncnormal" and self.low is None and self.high is None:
            raise ValueError("low: truncnormal needs low and/or high (use normal otherwise) (None)")
        if self.dist == "choice":
            if self.weights is not None:
                if len(self.weights) != len(self.values):
                    raise ValueError(f"weights: needs one weight per value ({list(self.weights)!r})")
                if not sum(self.weights) > 0:
                    raise ValueError(f"weights: must not all be 0 ({list(self.weights)!r})")

    @property
    def numeric(self) -> bool:
        return self.dist != "choice"

    def center(self, base):
        """A representative value (validation): the mean, the middle of the range, each choice."""
        if self.dist == "choice":
            return list(self.values)
        mean = self.mean if self.mean is not None else base
        if self.dist == "uniform" and self.rel is None:
            mean = 0.5 * (self.low + self.high)
        if self.dist == "truncnormal" and not (self.low if self.low is not None else -math.inf) <= mean \
                <= (self.high if self.high is not None else math.inf):
            mean = self.low if self.low is not None else self.high
        return [mean]

    def sample(self, u: float, base):
        """The value for the uniform number u in [0, 1) (inverse CDF)."""
        from scipy.special import ndtr, ndtri

        if self.dist == "choice":
            w = np.asarray(self.weights if self.weights is not None else [1.0] * len(self.values), float)
            c = np.cumsum(w) / w.sum()
            return self.values[min(int(np.searchsorted(c, u, side="right")), len(self.values) - 1)]
        if self.dist == "uniform":
            if self.rel is not None:
                lo, hi = base - self.rel * abs(base), base + self.rel * abs(base)
            else:
                lo, hi = self.low, self.high
            return float(lo + u * (hi - lo))
        mean = float(self.mean if self.mean is not None else base)
        sd = self.sd if self.sd is not None else self.sd_rel * abs(mean)
        if self.dist == "normal":
            return float(mean + sd * ndtri(max(u, 1e-300)))
        a = float(ndtr((self.low - mean) / sd)) if self.low is not None else 0.0
        b = float(ndtr((self.high - mean) / sd)) if self.high is not None else 1.0
        x = float(mean + sd * ndtri(min(max(a + u * (b - a), 1e-300), 1.0 - 1e-16)))
        return float(min(max(x, self.low if self.low is not None else -math.inf),
                         self.high if self.high is not None else math.inf))


@dataclass(frozen=True, kw_only=True)
class CampaignConfig:
    name: str = spec(doc="campaign name")
    description: str = spec("", doc="free text")
    base: str = spec(doc="base scenario file (relative to the campaign file)")
    set: Any = spec(None, doc="fixed overrides {dotted.key: value}, applied before the dispersions")
    runs: int = spec(1, ge=1, le=10_000_000, doc="runs per sweep grid point (Monte Carlo replicates)")
    seed: int = spec(ge=0, doc="campaign seed S: run i's parameters and seed come from (S, i) alone")
    dispersions: Any = spec(None, doc="{dotted.key: distribution}")
    sweep: Any = spec(None, doc="{dotted.key: [values]}: a full grid, crossed with runs")
    expect: Any = spec(None, doc="criteria (tow_sim.verdict), added to the base scenario's own")
    metrics: tuple[str, ...] = spec((), doc="run metrics to tabulate (empty: every numeric one)")
    keep_bags: Literal["none", "failed", "all"] = spec("failed", doc="which runs keep DIR/runs/NNNNNN/run.mcap")
    timeout_s: float = spec(600.0, gt=0.0, doc="wall-clock limit of one run (s); a run over it is a 'timeout' row")


@dataclass(frozen=True)
class RunParams:
    index: int
    grid: int
    replicate: int
    seed: int
    values: dict            # {key: value}: sweep values then dispersed values, in file order
    overrides: tuple        # every --set string of the run: campaign set, sweep, dispersions


def format_value(v) -> str:
    """A --set value that the config engine reads back as exactly ``v`` (floats by repr)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, str):
        try:
            if yaml.safe_load(v) == v and "\n" not in v:
                return v
        except yaml.YAMLError:
            pass
        return json.dumps(v)
    return json.dumps(v)


def shell_command(argv: list[str]) -> str:
    import shlex

    return " ".join(shlex.quote(a) for a in argv)


def _get(obj, parts):
    for p in parts:
        if isinstance(p, int):
            if not isinstance(obj, (list, tuple)) or p >= len(obj):
                raise KeyError(p)
            obj = obj[p]
        else:
            if not dataclasses.is_dataclass(obj) or p not in {f.name for f in dataclasses.fields(obj)}:
                raise KeyError(p)
            obj = getattr(obj, p)
    return obj


def _stream(seed: int, *key) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=tuple(key))))


def key_tag(key: str) -> int:
    return zlib.crc32(key.encode("utf-8"))


class Campaign:
    """A validated campaign: ``len(c)`` runs, ``c.params(i)`` the parameters of run i."""

    def __init__(self, cfg: CampaignConfig, path: str, base_path: str, set_overrides: list[str],
                 dispersions: dict, sweep: dict, expect, base_cfg, base_values: dict):
        self.cfg = cfg
        self.path = path
        self.base_path = base_path
        self.set_overrides = set_overrides
        self.dispersions = dispersions
        self.sweep = sweep
        self.expect = expect
        self.base_cfg = base_cfg
        self.base_values = base_values
        self.grid = list(itertools.product(*sweep.values())) if sweep else [()]

    def __len__(self):
        return len(self.grid) * self.cfg.runs

    @property
    def name(self) -> str:
        return self.cfg.name

    @property
    def parameter_keys(self) -> list[str]:
        return list(self.sweep) + [k for k in self.dispersions if k not in self.sweep]

    def params(self, i: int) -> RunParams:
        n = len(self)
        if not 0 <= i < n:
            raise IndexError(f"run {i} outside 0..{n - 1}")
        R = self.cfg.runs
        g, r = divmod(i, R)
        S = self.cfg.seed
        seed = int(_stream(S, r, 0).integers(0, 2 ** 31 - 1))
        values = dict(zip(self.sweep, self.grid[g]))
        for key, d in self.dispersions.items():
            u = float(_stream(S, r, 1, key_tag(key)).random())
            v = d.sample(u, self.base_values.get(key))
            if d.numeric and isinstance(self.base_values.get(key), int) and not isinstance(self.base_values[key], bool):
                v = int(round(v))
            values[key] = v
        ov = list(self.set_overrides) + [f"{k}={format_value(v)}" for k, v in values.items()]
        return RunParams(i, g, r, seed, values, tuple(ov))

    def command(self, p: RunParams, out_dir: str) -> str:
        """The ``tow-sil run`` command that reproduces run p bit for bit."""
        argv = ["tow-sil", "run", os.path.relpath(self.base_path) if not os.path.isabs(self.base_path)
                else self.base_path, "--mode", "headless", "--out", out_dir, "--seed", str(p.seed)]
        for o in p.overrides:
            argv += ["--set", o]
        return shell_command(argv)

    def fingerprint(self) -> str:
        """Hash of what decides the rows (campaign and scenario file contents, resolved)."""
        h = hashlib.sha256()
        h.update(json.dumps({"cfg": dataclasses.asdict(self.cfg), "set": self.set_overrides,
                             "base": os.path.abspath(self.base_path)}, sort_keys=True, default=str).encode())
        with open(self.base_path, "rb") as fh:
            h.update(fh.read())
        return h.hexdigest()[:16]


def _mapping(tree, key: str, raw) -> dict:
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise ConfigError(tree.origin(key), key, "must be a mapping {dotted.key: ...}", raw)
    return raw


def load_campaign(path: str) -> Campaign:
    """Read and validate a campaign file; ConfigError (one line: file, key, value) on any problem."""
    from tow_sim.core.config import load_scenario

    tree = load_yaml_tree(path)
    cfg = build(CampaignConfig, tree)
    file = path
    base = cfg.base if os.path.isabs(cfg.base) else os.path.normpath(os.path.join(os.path.dirname(path), cfg.base))
    if not os.path.isfile(base):
        raise ConfigError(file, "base", "scenario file not found", cfg.base)
    set_raw = _mapping(tree, "set", cfg.set)
    set_ov = []
    for k, v in set_raw.items():
        _check_key(file, "set", k)
        set_ov.append(f"{k}={format_value(v)}")
    try:
        base_cfg = load_scenario(base, set_ov)
    except ConfigError as exc:
        raise ConfigError(file, "base", f"the base scenario with set does not load: {exc}") from None

    sweep = {}
    for k, v in _mapping(tree, "sweep", cfg.sweep).items():
        _check_key(file, "sweep", k)
        if not isinstance(v, list) or not v:
            raise ConfigError(file, f"sweep.{k}", "must be a non-empty list of values", v)
        sweep[k] = list(v)
    disp = {}
    for k, v in _mapping(tree, "dispersions", cfg.dispersions).items():
        _check_key(file, "dispersions", k)
        if k in sweep:
            raise ConfigError(file, f"dispersions.{k}", "is also swept: a key is either swept or dispersed")
        if not isinstance(v, dict):
            raise ConfigError(file, f"dispersions.{k}", "must be a mapping {dist: normal|uniform|truncnormal|choice, ...}", v)
        disp[k] = build_section(Distribution, v, tree, f"dispersions.{k}")
    for k in list(sweep) + list(disp):
        if k in ("seed",):
            raise ConfigError(file, k, "the run seed is drawn per run from the campaign seed; it cannot be swept or dispersed")

    # a list element of a key the scenario leaves at its default (e.g. a sensor bias vector):
    # the whole default list is set first, so that name[i] has a list to go into
    from tow_runtime.config import apply_overrides

    tree_b = apply_overrides(load_yaml_tree(base), list(set_ov))
    for k in list(sweep) + list(disp):
        parts = split_key(k)
        if not isinstance(parts[-1], int):
            continue
        parent = re.sub(r"(\[\d+\])+$", "", k)
        if _tree_get(tree_b.data, split_key(parent)) is None:
            try:
                dv = _get(base_cfg, split_key(parent))
            except KeyError:
                raise ConfigError(file, f"{'sweep' if k in sweep else 'dispersions'}.{k}",
                                  "not a key of the base scenario") from None
            if isinstance(dv, (list, tuple)):
                ov = f"{parent}={format_value(list(dv))}"
                set_ov.append(ov)
                apply_overrides(tree_b, [ov])

    base_values = {}
    for k, d in disp.items():
        try:
            bv = _get(base_cfg, split_key(k))
        except (KeyError, ConfigError):
            raise ConfigError(file, f"dispersions.{k}", "not a key of the base scenario") from None
        if d.numeric:
            if isinstance(bv, bool) or not isinstance(bv, (int, float)):
                raise ConfigError(file, f"dispersions.{k}", f"{d.dist} needs a numeric key; the base value is", bv)
            if d.sd_rel is not None and (d.mean if d.mean is not None else bv) == 0:
                raise ConfigError(file, f"dispersions.{k}.sd_rel", "is relative to a mean of 0: give sd", d.sd_rel)
            if d.rel is not None and bv == 0:
                raise ConfigError(file, f"dispersions.{k}.rel", "is relative to a base value of 0: give low/high", d.rel)
        base_values[k] = bv
    # every value a run can take is validated by the scenario schema: each sweep value, each
    # choice, the centre of each continuous distribution (a draw far in a tail that leaves a
    # key's range is that run's error row, not a bad file)
    for k, vals in sweep.items():
        for j, v in enumerate(vals):
            _try(base, set_ov, k, v, file, f"sweep.{k}[{j}]")
    for k, d in disp.items():
        for v in d.center(base_values[k]):
            _try(base, set_ov, k, v, file, f"dispersions.{k}")

    metrics = list(cfg.metrics)
    if metrics:
        from tow_sim.analysis.runmetrics import METRIC_KEYS
        for j, m in enumerate(metrics):
            if m not in METRIC_KEYS:
                raise ConfigError(file, f"metrics[{j}]", f"unknown metric (known: {', '.join(METRIC_KEYS)})", m)
    expect = _expect(cfg.expect, file, base_cfg)
    set_ov = set_ov + expect_override(base_cfg, expect)
    return Campaign(cfg, path, base, set_ov, disp, sweep, expect, base_cfg, base_values)


def _tree_get(node, parts):
    for p in parts:
        if isinstance(p, int):
            if not isinstance(node, list) or p >= len(node):
                return None
            node = node[p]
        else:
            if not isinstance(node, dict) or p not in node:
                return None
            node = node[p]
    return node


def _check_key(file, section, k):
    if not isinstance(k, str) or not k:
        raise ConfigError(file, section, "keys must be dotted scenario keys", k)
    try:
        split_key(k)
    except ConfigError:
        raise ConfigError(file, f"{section}.{k}", "malformed key (dotted names, list elements as name[i])") from None


def _try(base, set_ov, key, value, file, where):
    from tow_sim.core.config import load_scenario

    try:
        load_scenario(base, set_ov + [f"{key}={format_value(value)}"])
    except ConfigError as exc:
        prob = exc.problem if exc.key == key else f"{exc.key}: {exc.problem}"
        raise ConfigError(file, where, prob, value) from None


def _expect(raw, file, base_cfg):
    """The campaign's criteria, parsed and checked by the verdict core (one source of truth):
    ids unique across the scenario's and the campaign's, windows inside the base run."""
    if raw is None or raw == []:
        return ()
    from tow_sim.verdict import parse_criteria

    if not isinstance(raw, list):
        raise ConfigError(file, "expect", "must be a list of criteria", raw)
    crit = parse_criteria(raw, origin=file, duration_s=base_cfg.sim.duration_s)
    own = {c.id for c in base_cfg.expect}
    for j, c in enumerate(crit):
        if c.id in own:
            raise ConfigError(file, f"expect[{j}].id", "duplicate id, also in the base scenario's expect", c.id)
    return crit


def expect_override(base_cfg, crit) -> list[str]:
    """The ``--set expect=[...]`` that gives a run the scenario's criteria and the campaign's (as
    ``tow-sil test`` passes a case's): empty when the campaign adds none."""
    if not crit:
        return []
    from tow_sim.verdict import criterion_dict

    return ["expect=" + json.dumps([criterion_dict(c) for c in tuple(base_cfg.expect) + tuple(crit)])]

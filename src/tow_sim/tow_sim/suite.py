"""Test suites: ``tow-sil test SUITE.yaml`` runs cases (a scenario + overrides + faults + extra
criteria), judges each by its criteria, writes JUnit XML and an HTML index.

Suite file (validated like a scenario: unknown keys, wrong types... fail naming file, key, value)::

    name: paper
    description: ...
    expect: [...]                                    # added to every case
    cases:
      - name: case1                                  # unique; the run directory DIR/case1
        scenario: ../scenarios/case1_lateral_maneuver.yaml   # relative to the suite file
        set: {sim.duration_s: 10.0}                  # --set overrides (dotted key: value)
        faults: [{id: vg, target: sensors.vertical_gyro, kind: bias, value: 0.0175, start_s: 2}]
        seed: 7
        expect: [...]                                # added to the scenario's and the suite's

Each case is one ``tow-sil run`` subprocess (``--mode`` of the suite command; lockstep/realtime
runs lease their own ROS_DOMAIN_ID, so cases run in parallel with ``--jobs``); the case's
criteria go to it as ``--set expect=[...]`` (the scenario's and the case's), so the case's
``summary.json`` ``verdict`` is the case's verdict.  With ``--autopilot external`` the suite
leases the domain, starts the flight-computer command with ``tow_msgs_py.dds.ros_env(domain)``
(its own process group, output in DIR/<case>/fc.log) and ends it after the case.

A case passes when its run completed and every criterion passed; it *fails* when the run did not
complete or a criterion failed; it is an *error* when it could not be judged (a criterion that
cannot be evaluated, no summary.json).  Exit code of the suite: 2 if any case is an error (or the
suite file is bad), else 1 if any failed, else 0.
"""
from __future__ import annotations

import html
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import xml.etree.ElementTree as ET
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any, Optional

from tow_runtime.config import ConfigError, load_config, spec

from .verdict.criteria import Criterion, check_criteria, criterion_dict

__all__ = ["CaseConfig", "SuiteConfig", "Case", "load_suite", "run_suite", "CaseResult",
           "write_junit", "write_index"]

_NAME = re.compile(r"^[A-Za-z0-9_.\-]+$")


@dataclass(frozen=True, kw_only=True)
class CaseConfig:
    name: str = spec(doc="case name, unique in the suite (letters, digits, _ . -): its run directory")
    scenario: str = spec(doc="scenario file, relative to the suite file")
    description: str = spec("", doc="free text")
    set: Any = spec(None, doc="mapping of dotted scenario keys to values (as --set key=value)")
    faults: Any = spec(None, doc="fault entries added to the scenario's faults: (docs/faults.md)")
    seed: Optional[int] = spec(None, ge=0, doc="seed of the run (default: the scenario's)")
    expect: tuple[Criterion, ...] = spec(default_factory=tuple, doc="criteria added to the scenario's expect:")

    def validate(self):
        if not _NAME.match(self.name):
            raise ValueError(f"name: must be letters, digits, _ . - ({self.name!r})")
        if self.set is not None:
            if not isinstance(self.set, dict):
                raise ValueError(f"set: must be a mapping of dotted keys to values ({self.set!r})")
            for k in self.set:
                if not isinstance(k, str) or not k or any(not p for p in k.split(".")):
                    raise ValueError(f"set: bad key ({k!r})")
                if k == "expect":
                    raise ValueError("set: give the case's criteria in its expect: list, not in set ('expect')")
        if self.faults is not None:
            if not isinstance(self.faults, list) or not all(isinstance(f, dict) for f in self.faults):
                raise ValueError(f"faults: must be a list of fault mappings ({self.faults!r})")


@dataclass(frozen=True, kw_only=True)
class SuiteConfig:
    name: str = spec(doc="suite name (the JUnit testsuite name)")
    description: str = spec("", doc="free text")
    expect: tuple[Criterion, ...] = spec(default_factory=tuple, doc="criteria added to every case (e.g. the run's health counters)")
    cases: tuple[CaseConfig, ...] = spec(min_length=1, doc="the cases")

    def validate(self):
        if not _NAME.match(self.name):
            raise ValueError(f"name: must be letters, digits, _ . - ({self.name!r})")
        seen = {}
        for i, c in enumerate(self.cases):
            if c.name in seen:
                raise ValueError(f"cases[{i}].name: duplicate case name, also cases[{seen[c.name]}] ({c.name!r})")
            seen[c.name] = i


@dataclass
class Case:
    """A validated case, ready to run."""
    name: str
    scenario: str                  # absolute path
    overrides: list                # --set strings (the case's set, without expect)
    fault_options: list            # --fault strings
    seed: int | None
    criteria: tuple                # the scenario's + the case's
    duration_s: float
    description: str = ""


def _yaml_value(v) -> str:
    return json.dumps(v)           # JSON is YAML: numbers, strings, lists, mappings, booleans


def load_suite(path: str) -> tuple[SuiteConfig, list[Case]]:
    """Load and validate a suite and every case's scenario (with its overrides, faults and
    criteria); ConfigError names the suite file and ``cases[i]...``."""
    from tow_sim.core.config import load_scenario

    suite = load_config(SuiteConfig, path)
    base = os.path.dirname(os.path.abspath(path))
    cases = []
    for i, c in enumerate(suite.cases):
        scen = c.scenario if os.path.isabs(c.scenario) else os.path.normpath(os.path.join(base, c.scenario))
        if not os.path.isfile(scen):
            raise ConfigError(path, f"cases[{i}].scenario", "file not found", c.scenario)
        overrides = [f"{k}={_yaml_value(v)}" for k, v in (c.set or {}).items()]
        faults = [",".join(f"{k}={_yaml_value(v)}" for k, v in f.items()) for f in (c.faults or [])]
        try:
            cfg = load_scenario(scen, overrides, faults)
        except ConfigError as exc:
            raise ConfigError(path, f"cases[{i}] ({c.name})", str(exc)) from None
        crit = tuple(cfg.expect) + tuple(suite.expect) + tuple(c.expect)
        try:
            check_criteria(suite.expect, cfg.sim.duration_s, prefix="expect")
            check_criteria(c.expect, cfg.sim.duration_s, prefix=f"cases[{i}].expect")
        except ValueError as exc:
            key, _, rest = str(exc).partition(": ")
            raise ConfigError(path, key, f"case {c.name}: {rest}") from None
        where = {x.id: f"the scenario {os.path.basename(scen)}" for x in cfg.expect}
        for j, x in enumerate(suite.expect):
            if x.id in where:
                raise ConfigError(path, f"expect[{j}].id", f"case {c.name}: duplicate id, also in {where[x.id]}", x.id)
            where[x.id] = "the suite's expect"
        for j, x in enumerate(c.expect):
            if x.id in where:
                raise ConfigError(path, f"cases[{i}].expect[{j}].id", f"duplicate id, also in {where[x.id]}", x.id)
        cases.append(Case(name=c.name, scenario=scen, overrides=overrides, fault_options=faults,
                          seed=c.seed, criteria=crit,
                          duration_s=cfg.sim.duration_s, description=c.description or cfg.description))
    return suite, cases


# ------------------------------------------------------------------ running
@dataclass
class CaseResult:
    name: str
    status: str = "error"                   # pass | fail | error
    message: str = ""                       # one line: why it failed / errored
    run_dir: str = ""
    wall_s: float = 0.0
    exit_code: int | None = None
    verdict: dict | None = None
    summary: dict | None = None
    table: str = ""
    fc: dict | None = None                  # external flight computer: command, exit code, log
    report: str | None = None               # DIR/<case>/report/index.html
    stderr_tail: list = field(default_factory=list)

    def counts(self) -> tuple[int, int]:
        """(criteria passed, criteria evaluated): skipped ones are not counted."""
        v = self.verdict or {}
        return int(v.get("n_passed", 0)), int(v.get("n_criteria", 0)) - int(v.get("n_skipped", 0))

    def skipped(self) -> int:
        return int((self.verdict or {}).get("n_skipped", 0))


def _describe_failures(verdict: dict) -> str:
    from .verdict.criteria import BOUND_TEXT, fmt_value
    parts = []
    for c in verdict.get("criteria", []):
        if c.get("error"):
            parts.append(f"{c['id']} ({c['signal']}): not evaluated: {c['error']}")
        elif not c.get("passed") and not c.get("skipped"):
            meas = fmt_value(c.get("measured"))
            if c.get("measured") is not None and c.get("measured_unit"):
                meas += f" {c['measured_unit']}"
            margin = "" if c.get("margin") is None else f", margin {fmt_value(c['margin'])}"
            parts.append(f"{c['id']} ({c['signal']} {BOUND_TEXT[c['test']].format(fmt_value(c['bound']))}): "
                         f"measured {meas}{margin}")
    return "; ".join(parts)


def _table_from_json(verdict: dict) -> str:
    from .verdict.criteria import Result, format_table
    rows = []
    for c in verdict.get("criteria", []):
        rows.append(Result(**{k: c.get(k) for k in Result.__dataclass_fields__}))
    return format_table(rows) if rows else "(no criteria)"


def _start_fc(cmd: str, domain: int, log_path: str, cwd: str):
    from tow_msgs_py import dds
    log = open(log_path, "w", encoding="utf-8")
    p = subprocess.Popen(cmd, shell=True, env=dds.ros_env(domain), cwd=cwd, stdout=log,
                         stderr=subprocess.STDOUT, start_new_session=True)
    return p, log


def _stop_fc(p, log, grace_s: float = 5.0) -> int | None:
    if p.poll() is None:
        try:
            os.killpg(p.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
        try:
            p.wait(timeout=grace_s)
        except subprocess.TimeoutExpired:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait(timeout=grace_s)
    log.close()
    return p.returncode


def run_case(case: Case, out_dir: str, mode: str, autopilot: str = "internal", fc_cmd: str | None = None,
             report: bool = True, timeout_s: float | None = None, extra_args=()) -> CaseResult:
    """Run one case as a ``tow-sil run`` subprocess into ``out_dir`` and judge it."""
    res = CaseResult(name=case.name, run_dir=os.path.abspath(out_dir))
    os.makedirs(out_dir, exist_ok=True)
    crit = json.dumps([criterion_dict(c) for c in case.criteria])
    cmd = [sys.executable, "-m", "tow_sim.cli", "run", case.scenario, "--mode", mode, "--out", out_dir,
           "--quiet", *sum((["--set", o] for o in case.overrides), []), "--set", f"expect={crit}",
           *sum((["--fault", f] for f in case.fault_options), []), *extra_args]
    if case.seed is not None:
        cmd += ["--seed", str(case.seed)]
    lease = fc = fc_log = None
    t0 = time.perf_counter()
    try:
        if autopilot == "external":
            from tow_msgs_py import dds
            lease = dds.allocate_domain_id()
            cmd += ["--autopilot", "external", "--domain-id", str(lease.domain_id)]
            fc, fc_log = _start_fc(fc_cmd, lease.domain_id, os.path.join(out_dir, "fc.log"), os.getcwd())
            res.fc = {"command": fc_cmd, "domain_id": lease.domain_id, "log": os.path.join(out_dir, "fc.log")}
        try:
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
            res.exit_code = p.returncode
            res.stderr_tail = p.stderr.strip().splitlines()[-5:]
        except subprocess.TimeoutExpired:
            res.exit_code = None
            res.stderr_tail = [f"case timed out after {timeout_s} s"]
    finally:
        if fc is not None:
            rc = _stop_fc(fc, fc_log)
            res.fc["exit_code"] = rc
        if lease is not None:
            lease.release()
    res.wall_s = time.perf_counter() - t0
    sp = os.path.join(out_dir, "summary.json")
    if os.path.isfile(sp):
        try:
            with open(sp, encoding="utf-8") as fh:
                res.summary = json.load(fh)
        except (OSError, ValueError):
            res.summary = None
    if res.summary is None:
        res.status = "error"
        why = res.stderr_tail[-1] if res.stderr_tail else f"exit code {res.exit_code}"
        res.message = f"the run wrote no summary.json ({why})"
        return res
    res.verdict = res.summary.get("verdict") or {"status": "error", "run_error": "no verdict in summary.json", "criteria": []}
    res.table = _table_from_json(res.verdict)
    vs = res.verdict.get("status")
    if not res.summary.get("ok", False):
        res.status = "fail"
        res.message = f"the run did not complete: {res.summary.get('error')}"
    elif vs == "error":
        res.status = "error"
        res.message = _describe_failures(res.verdict) or str(res.verdict.get("run_error"))
    elif vs == "fail":
        n_fail = res.verdict.get("n_failed", 0)
        res.status = "fail"
        res.message = f"{n_fail} criteria failed: " + _describe_failures(res.verdict)
    else:
        res.status = "pass"
        p_, n = res.counts()
        res.message = f"{p_}/{n} criteria passed" + (f", {res.skipped()} skipped (beyond the shortened run)"
                                                      if res.skipped() else "")
    if report and res.summary.get("bag") and os.path.isfile(res.summary["bag"]):
        rdir = os.path.join(out_dir, "report")
        r = subprocess.run([sys.executable, "-m", "tow_sim.cli", "report", out_dir, "--out", rdir, "--quiet"],
                           capture_output=True, text=True)
        if r.returncode == 0:
            res.report = os.path.join(rdir, "index.html")
    return res


def run_suite(suite: SuiteConfig, cases: list, out_dir: str, mode: str = "headless", jobs: int = 1,
              autopilot: str = "internal", fc_cmd: str | None = None, report: bool = True,
              progress=None, timeout_s: float | None = None) -> list:
    """Run the cases (``jobs`` at a time), in suite order in the result list."""
    results: list = [None] * len(cases)
    lock = threading.Lock()
    done = [0]

    def one(i):
        r = run_case(cases[i], os.path.join(out_dir, cases[i].name), mode, autopilot, fc_cmd, report, timeout_s)
        results[i] = r
        with lock:
            done[0] += 1
            if progress:
                progress(done[0], len(cases), r)
        return r

    with ThreadPoolExecutor(max_workers=max(1, jobs)) as ex:
        list(ex.map(one, range(len(cases))))
    return results


# ------------------------------------------------------------------ outputs
def write_junit(path: str, suite: SuiteConfig, results: list, total_s: float, timestamp: str) -> None:
    """JUnit XML as Jenkins (junit plugin, xunit junit-10.xsd) and GitLab read it: one
    <testsuite>, one <testcase> per case (classname tow_sil.<suite>), a <failure> (failed criteria
    or an incomplete run) or <error> (not judged) with a one-line message and the verdict table,
    the run directory in <system-out>."""
    n_fail = sum(r.status == "fail" for r in results)
    n_err = sum(r.status == "error" for r in results)
    root = ET.Element("testsuites", name=suite.name, tests=str(len(results)), failures=str(n_fail),
                      errors=str(n_err), time=f"{total_s:.3f}")
    ts = ET.SubElement(root, "testsuite", name=suite.name, tests=str(len(results)), failures=str(n_fail),
                       errors=str(n_err), skipped="0", time=f"{total_s:.3f}", timestamp=timestamp,
                       hostname=socket.gethostname() or "localhost", id="0", package="tow_sil")
    props = ET.SubElement(ts, "properties")
    ET.SubElement(props, "property", name="description", value=suite.description.strip() or suite.name)
    for r in results:
        tc = ET.SubElement(ts, "testcase", name=r.name, classname=f"tow_sil.{suite.name}", time=f"{r.wall_s:.3f}")
        body = r.table
        if r.status == "fail":
            el = ET.SubElement(tc, "failure", message=r.message, type="verdict" if r.summary and r.summary.get("ok") else "run")
            el.text = body
        elif r.status == "error":
            el = ET.SubElement(tc, "error", message=r.message, type="error")
            el.text = "\n".join([body, *r.stderr_tail])
        out = [f"run directory: {r.run_dir}"]
        if r.report:
            out.append(f"report: {r.report}")
        if r.fc:
            out.append(f"flight computer: {r.fc.get('command')} (ROS_DOMAIN_ID={r.fc.get('domain_id')}, "
                       f"exit code {r.fc.get('exit_code')}, log {r.fc.get('log')})")
        out.append(r.table)
        ET.SubElement(tc, "system-out").text = "\n".join(out)
    ET.indent(root)
    tmp = path + ".part"
    ET.ElementTree(root).write(tmp, encoding="utf-8", xml_declaration=True)
    os.replace(tmp, path)


def write_index(path: str, suite: SuiteConfig, results: list, total_s: float, meta: dict) -> None:
    """DIR/index.html: one row per case (status, criteria, wall time, why), links to each case's
    report, summary.json and run.mcap, and every case's verdict table."""
    base = os.path.dirname(os.path.abspath(path))
    colour = {"pass": "#1a7f37", "fail": "#cf222e", "error": "#9a6700"}

    def rel(p):
        return html.escape(os.path.relpath(p, base))

    rows = []
    for r in results:
        p_, n = r.counts()
        links = []
        if r.report:
            links.append(f'<a href="{rel(r.report)}">report</a>')
        for f in ("summary.json", "run.mcap", "fc.log"):
            fp = os.path.join(r.run_dir, f)
            if os.path.isfile(fp):
                links.append(f'<a href="{rel(fp)}">{f}</a>')
        rows.append(f'<tr><td><a href="#{html.escape(r.name)}">{html.escape(r.name)}</a></td>'
                    f'<td style="color:{colour[r.status]};font-weight:bold">{r.status.upper()}</td>'
                    f"<td>{p_}/{n}</td><td>{r.wall_s:.1f}</td><td>{' '.join(links)}</td>"
                    f"<td>{html.escape(r.message)}</td></tr>")
    details = "".join(f'<h3 id="{html.escape(r.name)}">{html.escape(r.name)}: {r.status.upper()}</h3>'
                      f"<pre>{html.escape(r.table)}</pre>" for r in results)
    counts = {s: sum(r.status == s for r in results) for s in ("pass", "fail", "error")}
    doc = f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>tow-sil test {html.escape(suite.name)}</title>
<style>body{{font-family:sans-serif;margin:2em}} table{{border-collapse:collapse}}
td,th{{border:1px solid #ccc;padding:4px 8px;text-align:left;vertical-align:top}} pre{{background:#f6f8fa;padding:8px}}</style>
</head><body>
<h1>Suite {html.escape(suite.name)}</h1>
<p>{html.escape(suite.description)}</p>
<p>{counts['pass']} passed, {counts['fail']} failed, {counts['error']} errors; {len(results)} cases in {total_s:.1f} s.
Mode {html.escape(str(meta.get('mode')))}, autopilot {html.escape(str(meta.get('autopilot')))}
{('(' + html.escape(str(meta.get('fc_cmd'))) + ')') if meta.get('fc_cmd') else ''}, jobs {meta.get('jobs')}, {html.escape(str(meta.get('timestamp')))}.
JUnit XML: <a href="{rel(meta['junit'])}">{rel(meta['junit'])}</a></p>
<table><tr><th>case</th><th>result</th><th>criteria passed</th><th>wall [s]</th><th>files</th><th>why</th></tr>
{''.join(rows)}
</table>
<h2>Verdicts</h2>
{details}
</body></html>
"""
    tmp = path + ".part"
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(doc)
    os.replace(tmp, path)


def prepare_out_dir(out_dir: str, cases: list, overwrite: bool) -> None:
    """The suite's output directory: refused if it holds a previous suite result (index.html or a
    case directory) unless ``overwrite`` (``tow-sil test --overwrite``), which removes just those."""
    names = ["index.html", "junit.xml", "suite.json", *(c.name for c in cases)]
    present = [n for n in names if os.path.exists(os.path.join(out_dir, n))]
    if present and not overwrite:
        raise FileExistsError(f"{out_dir} already holds a suite result ({', '.join(present[:4])}"
                              f"{'...' if len(present) > 4 else ''}); give a new --out or --overwrite to replace it")
    for n in present:
        p = os.path.join(out_dir, n)
        if os.path.isdir(p):
            shutil.rmtree(p)
        else:
            os.remove(p)
    os.makedirs(out_dir, exist_ok=True)

"""tow-sil test (issue 13): suites, JUnit XML against the JUnit schema Jenkins/GitLab read,
junitparser, DIR/index.html, exit codes; the shipped suites load.  Headless cases of 3 s (~15 s
CPU in all); the external flight computer through a suite: tests/test_network_suite.py."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
import yaml

from tow_runtime.config import ConfigError

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
XSD = os.path.join(ROOT, "tests", "data", "junit-10.xsd")
SUITES = os.path.join(ROOT, "config", "suites")
SCEN = os.path.join(ROOT, "config", "scenarios")


def tow_sil(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "tow_sim.cli", *map(str, args)], capture_output=True,
                          text=True, cwd=ROOT, timeout=timeout)


def write_suite(path, cases, **top):
    path.write_text(yaml.safe_dump({"name": "mini", "description": "three 3 s cases", **top, "cases": cases},
                                   sort_keys=False))
    return path


@pytest.fixture(scope="module")
def mini(tmp_path_factory):
    """pass / fail / error: Case 1 for 3 s (its 12 s criteria skipped); the same with a criterion
    it cannot meet; the trim scenario (no sensors node) with a criterion on a sensor topic."""
    d = tmp_path_factory.mktemp("suite")
    case1 = os.path.join(SCEN, "case1_lateral_maneuver.yaml")
    suite = write_suite(d / "mini.yaml", [
        {"name": "ok", "scenario": case1, "set": {"sim.duration_s": 3.0}, "seed": 3},
        {"name": "too_soon", "scenario": case1, "set": {"sim.duration_s": 3.0},
         "expect": [{"id": "phi_t_45_at_3s", "signal": "phi_t_deg", "from_s": 2.5, "within": [40.0, 50.0]}]},
        {"name": "no_sensor", "scenario": os.path.join(SCEN, "towed_trim.yaml"), "set": {"sim.duration_s": 1.0},
         "expect": [{"id": "sensed", "signal": "phi_t_sensed_deg", "within": [-5.0, 5.0]}]},
    ], expect=[{"id": "no_failsafe", "signal": "failsafe_ticks", "equals": 0}])
    out = d / "out"
    r = tow_sil("test", suite, "--mode", "headless", "--jobs", "2", "--out", out, "--junit", d / "results.xml")
    return {"dir": d, "out": out, "r": r, "junit": d / "results.xml", "suite": suite}


def test_exit_code_progress_and_table(mini):
    r = mini["r"]
    assert r.returncode == 2, r.stdout + r.stderr            # an error case -> 2 (else 1 for the failure)
    assert r.stdout.count("] ok: PASS") == 1 and "] too_soon: FAIL" in r.stdout and "] no_sensor: ERROR" in r.stdout
    assert "1 passed, 1 failed, 1 errors" in r.stdout
    s = json.loads((mini["out"] / "suite.json").read_text())
    assert [c["status"] for c in s["cases"]] == ["pass", "fail", "error"]
    ok = s["cases"][0]
    # the scenario's criteria past 3 s are skipped, the suite's counter is evaluated
    crit = {c["id"]: c for c in ok["verdict"]["criteria"]}
    assert crit["phi_t_45_by_12s"]["skipped"] and crit["no_failsafe"]["passed"] and crit["starts_behind_p"]["passed"]
    summ = json.loads((mini["out"] / "ok" / "summary.json").read_text())
    assert summ["seed"] == 3 and summ["verdict"]["status"] == "pass"      # the case's seed and verdict


def test_junit_xml_validates_and_parses(mini):
    import xmlschema
    from junitparser import Error, Failure, JUnitXml
    schema = xmlschema.XMLSchema(XSD)
    schema.validate(str(mini["junit"]))
    # the schema does reject what Jenkins would not read (a testsuite without its name)
    bad = mini["dir"] / "bad.xml"
    bad.write_text(mini["junit"].read_text().replace('<testsuite name="mini"', "<testsuite"))
    assert not schema.is_valid(str(bad))
    xml = JUnitXml.fromfile(str(mini["junit"]))
    suites = list(xml)
    assert len(suites) == 1 and suites[0].name == "mini"
    ts = suites[0]
    assert (ts.tests, ts.failures, ts.errors) == (3, 1, 1)
    cases = {c.name: c for c in ts}
    assert set(cases) == {"ok", "too_soon", "no_sensor"}
    assert cases["ok"].is_passed and cases["ok"].classname == "tow_sil.mini"
    fail = cases["too_soon"].result[0]
    assert isinstance(fail, Failure) and "phi_t_45_at_3s" in fail.message and "measured" in fail.message
    assert "phi_t_45_at_3s" in fail.text                       # the verdict table in the body
    err = cases["no_sensor"].result[0]
    assert isinstance(err, Error) and "/tow/sensors/cable_angle" in err.message
    for c in cases.values():
        assert f"run directory: {mini['out'] / c.name}" in c.system_out
        assert float(c.time) > 0


def test_index_html_links_every_case(mini):
    html = (mini["out"] / "index.html").read_text()
    for name in ("ok", "too_soon", "no_sensor"):
        assert f'href="{name}/summary.json"' in html and f'href="{name}/run.mcap"' in html
    assert 'href="ok/report/index.html"' in html and os.path.isfile(mini["out"] / "ok" / "report" / "index.html")
    assert "FAIL" in html and "ERROR" in html


def test_out_dir_is_not_overwritten_without_overwrite(mini):
    r = tow_sil("test", mini["suite"], "--mode", "headless", "--out", mini["out"], "--case", "ok")
    assert r.returncode == 2 and "already holds a suite result" in r.stderr and "--overwrite" in r.stderr
    assert os.path.isfile(mini["out"] / "index.html")


def test_overwrite_replaces_a_suite_result_and_force_is_its_deprecated_alias(mini, tmp_path):
    out = tmp_path / "o"
    args = ("test", mini["suite"], "--mode", "headless", "--out", out, "--case", "ok", "--no-report", "--quiet")
    assert tow_sil(*args).returncode == 0
    for flag in ("--overwrite", "--force"):
        r = tow_sil(*args, flag)
        assert r.returncode == 0, r.stderr
        assert ("--force is deprecated, use --overwrite" in r.stderr) == (flag == "--force")
        assert os.path.isfile(out / "index.html")


@pytest.mark.parametrize("edit, key", [
    (lambda s: s["cases"][0].update(bogus=1), "cases[0].bogus"),
    (lambda s: s["cases"][1].update(name="ok"), "cases[1].name"),
    (lambda s: s["cases"][0].update(scenario="nope.yaml"), "cases[0].scenario"),
    (lambda s: s["cases"][0].update(set={"sim.duration_s": -1}), "cases[0] (ok)"),
    (lambda s: s["cases"][0].update(expect=[{"id": "x", "signal": "nope", "max": 1}]), "cases[0].expect[0].signal"),
    (lambda s: s["cases"][0].update(expect=[{"id": "no_failsafe", "signal": "roll_deg", "max": 1}]), "cases[0].expect[0].id: duplicate id, also in the suite's"),
    (lambda s: s["cases"][0].update(expect=[{"id": "starts_behind_p", "signal": "roll_deg", "max": 1}]), "cases[0].expect[0].id: duplicate id, also in the scenario"),
    (lambda s: s["cases"][0].update(expect=[{"id": "x", "signal": "roll_deg", "to_s": 9, "max": 1}]), "cases[0].expect[0].to_s"),
    (lambda s: s.update(cases=[]), "cases"),
])
def test_bad_suite_files_name_the_key(mini, tmp_path, edit, key):
    from tow_sim.suite import load_suite
    s = yaml.safe_load(mini["suite"].read_text())
    edit(s)
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(s))
    with pytest.raises(ConfigError) as ei:
        load_suite(str(p))
    assert str(ei.value).startswith(f"{p}: {key}") and "\n" not in str(ei.value), str(ei.value)


def test_a_bad_suite_file_exits_2_with_one_line_and_runs_nothing(mini, tmp_path):
    s = yaml.safe_load(mini["suite"].read_text())
    s["cases"][0]["set"] = {"cable.n_segments": 0}
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(s))
    r = tow_sil("test", p, "--mode", "headless", "--out", tmp_path / "o")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert f"{p}: cases[0] (ok)" in r.stderr and "cable.n_segments" in r.stderr, r.stderr
    assert not (tmp_path / "o").exists()


def test_command_line_checks():
    suite = os.path.join(SUITES, "smoke.yaml")
    r = tow_sil("test", suite, "--autopilot", "external")
    assert r.returncode == 2 and "--fc-cmd" in r.stderr
    r = tow_sil("test", suite, "--autopilot", "external", "--fc-cmd", "true", "--mode", "headless")
    assert r.returncode == 2 and "lockstep or realtime" in r.stderr
    r = tow_sil("test", suite, "--case", "nope", "--mode", "headless")
    assert r.returncode == 2 and "no case 'nope'" in r.stderr


def test_shipped_suites_load():
    from tow_sim.suite import load_suite
    suite, cases = load_suite(os.path.join(SUITES, "paper.yaml"))
    names = {os.path.basename(c.scenario) for c in cases}
    # every run result of the README's "What it reproduces" table, and deployment, tug turn, vortex trim
    assert {"roll_disturbance.yaml", "roll_sensor_offset.yaml", "pitch_accel_step.yaml", "case1_lateral_maneuver.yaml",
            "case2_retrieval.yaml", "case2_retrieval_scas_off.yaml", "deployment.yaml", "tug_turn.yaml",
            "vortex_trim.yaml"} <= names
    for c in cases:
        assert any(x.id == "no_failsafe" for x in c.criteria) and len(c.criteria) >= 4, c.name
    with pytest.raises(ConfigError):
        load_suite(os.path.join(SCEN, "case1_lateral_maneuver.yaml"))     # a scenario is not a suite
    suite, cases = load_suite(os.path.join(SUITES, "smoke.yaml"))
    assert sum(c.duration_s for c in cases) <= 10.0                         # under a minute in lockstep
    suite, cases = load_suite(os.path.join(SUITES, "faults.yaml"))
    shipped = {f for f in os.listdir(SCEN) if f.startswith("faults_")}
    assert shipped <= {os.path.basename(c.scenario) for c in cases}        # every fault scenario
    for c in cases:
        assert c.fault_options or os.path.basename(c.scenario) in shipped, c.name
        assert len(c.criteria) >= 4, c.name

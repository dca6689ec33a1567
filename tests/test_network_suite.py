"""tow-sil test --autopilot external (issue 13): tests/fc_minimal.py (rclpy + message packages
only) driven through the shipped smoke suite gets a verdict per case, each case on its own ROS
domain (--jobs 2); the same flight computer sending malformed commands fails the contract
criteria, with the counts in the JUnit failure.  ~25 s wall for the two suite runs."""
import sys
import shlex
import json
import os

from junitparser import Failure, JUnitXml

from test_network_support import FC, REPO, run_tow_sil, shared

SMOKE = str(REPO / "config" / "suites" / "smoke.yaml")


def _make(base):
    good = run_tow_sil("test", SMOKE, "--autopilot", "external", "--fc-cmd", f"{shlex.quote(sys.executable)} {FC} --idle-exit 3",
                       "--jobs", "2", "--no-report", "--out", base / "good", timeout=400)
    bad = run_tow_sil("test", SMOKE, "--autopilot", "external", "--case", "case1_start", "--no-report",
                      "--fc-cmd", f"{shlex.quote(sys.executable)} {FC} --idle-exit 3 --bad-commands", "--out", base / "bad", timeout=400)
    return {k: {"rc": r.returncode, "out": r.stdout, "err": r.stderr, "dir": str(base / k)}
            for k, r in (("good", good), ("bad", bad))}


def test_external_flight_computer_gets_a_verdict_per_case(tmp_path_factory):
    r = shared(tmp_path_factory, "suite_fc", _make)
    g = r["good"]
    assert g["rc"] == 0, g["out"] + g["err"]
    s = json.load(open(os.path.join(g["dir"], "suite.json")))
    assert [c["status"] for c in s["cases"]] == ["pass", "pass"] and s["autopilot"] == "external"
    doms = set()
    for c in s["cases"]:
        summ = json.load(open(os.path.join(c["run_dir"], "summary.json")))
        assert summ["autopilot"] == "external" and summ["ok"] and summ["domain_id"] == c["fc"]["domain_id"]
        doms.add(summ["domain_id"])
        assert c["verdict"]["status"] == "pass" and c["verdict"]["n_criteria"] - c["verdict"]["n_skipped"] >= 5
        log = open(c["fc"]["log"]).read()
        assert "FC READY" in log and "FC DONE" in log, log       # the suite started and ended it
        assert c["fc"]["exit_code"] is not None
    assert len(doms) == 2                                         # each case on its own domain
    xml = JUnitXml.fromfile(os.path.join(g["dir"], "junit.xml"))
    assert [c.is_passed for ts in xml for c in ts] == [True, True]


def test_bad_commands_fail_the_contract_criteria(tmp_path_factory):
    r = shared(tmp_path_factory, "suite_fc", _make)
    b = r["bad"]
    assert b["rc"] == 1, b["out"] + b["err"]
    xml = JUnitXml.fromfile(os.path.join(b["dir"], "junit.xml"))
    (case,) = [c for ts in xml for c in ts]
    fail = case.result[0]
    assert isinstance(fail, Failure)
    assert "no_rejected_commands" in fail.message and "no_clamped_commands" in fail.message, fail.message
    s = json.load(open(os.path.join(b["dir"], "suite.json")))
    crit = {c["id"]: c for c in s["cases"][0]["verdict"]["criteria"]}
    assert crit["no_rejected_commands"]["measured"] >= 3 and crit["no_clamped_commands"]["measured"] >= 1
    assert crit["every_tick_answered"]["passed"]                 # a rejected command still answers its tick

"""Issue 5, done-when 5: Case 1 and Case 2 pass the same checks when run in the lockstep SIL
node network (separate processes over DDS, recorded by the recorder node)."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

import test_paper_cases as hl   # the headless checks, reused verbatim

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCEN = os.path.join(ROOT, "config", "scenarios")


@pytest.fixture(scope="module")
def sil_runs(tmp_path_factory):
    cache = {}

    def get(name, *overrides):
        key = (name, overrides)
        if key not in cache:
            out = str(tmp_path_factory.mktemp("sil_" + name))
            cmd = [sys.executable, "-m", "tow_sim.cli", "run", os.path.join(SCEN, name + ".yaml"),
                   "--mode", "lockstep", "--out", out, "--quiet"]
            for o in overrides:
                cmd += ["--set", o]
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
            assert p.returncode == 0, p.stderr[-3000:]
            with open(os.path.join(out, "summary.json")) as fh:
                s = json.load(fh)
            assert s["ok"] and s["mode"] == "lockstep", s
            cache[key] = (out, s)
        return cache[key]
    return get


def test_case1_in_the_sil_network(sil_runs):
    hl.test_case1_lateral_maneuver(sil_runs)


def test_case2_retrieval_profile_in_the_sil_network(sil_runs):
    hl.test_case2_retrieval_profile(sil_runs)


def test_case2_scas_off_in_the_sil_network(sil_runs):
    hl.test_case2_scas_off_pitch_grows_and_loops(sil_runs)


def test_case2_scas_on_in_the_sil_network(sil_runs):
    hl.test_case2_scas_on_decays(sil_runs)

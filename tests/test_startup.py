"""Start-up of the tow-sil program (issue 14; figures: bench/bench_campaign.py --only 4): what the
cuts rely on stays true.

* the config engine's libyaml loader gives the same Python objects as ``yaml.safe_load`` for
  every shipped YAML file (tow_runtime.config.yaml_load);
* a `tow-sil run` process runs with one OpenBLAS thread (unless the caller set another) and
  does not load ``coverage`` (numba would import it for nothing), nor scipy.signal.
"""
import glob
import json
import os
import subprocess
import sys

import yaml

from tow_runtime.config import yaml_load

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASE1 = os.path.join(ROOT, "config", "scenarios", "case1_lateral_maneuver.yaml")


def test_yaml_load_is_safe_load_on_every_shipped_file():
    files = sorted(glob.glob(os.path.join(ROOT, "config", "**", "*.yaml"), recursive=True))
    assert len(files) > 20
    assert getattr(yaml, "__with_libyaml__", False)          # the fast path is the one tested
    for f in files:
        text = open(f, encoding="utf-8").read()
        a, b = yaml.safe_load(text), yaml_load(text)
        assert a == b and repr(a) == repr(b), f          # repr: 1 vs 1.0 vs True would differ


PROBE = """
import atexit, json, os, sys
def report():
    print("@probe " + json.dumps({"blas": os.environ.get("OPENBLAS_NUM_THREADS"),
        "loaded": sorted(m for m in ("coverage", "scipy.signal", "numba") if sys.modules.get(m) is not None)}),
        file=sys.stderr)
atexit.register(report)
sys.argv = ["tow-sil"] + sys.argv[1:]
from tow_sim.cli import entry
sys.exit(entry())
"""


def _probe(tmp_path, env):
    r = subprocess.run([sys.executable, "-c", PROBE, "run", CASE1, "--mode", "headless", "--out",
                        str(tmp_path / "o"), "--set", "sim.duration_s=0.1", "--quiet"],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    line = [ln for ln in r.stderr.splitlines() if ln.startswith("@probe ")]
    assert line, r.stderr[-2000:]
    return json.loads(line[-1][len("@probe "):])


def test_a_run_process_has_one_blas_thread_and_no_coverage(tmp_path):
    env = {k: v for k, v in os.environ.items()
           if k not in ("OPENBLAS_NUM_THREADS", "COVERAGE_PROCESS_START", "COVERAGE_PROCESS_CONFIG")}
    p = _probe(tmp_path, env)
    assert p["blas"] == "1", p
    assert "numba" in p["loaded"], p                      # the probe saw a real run
    assert "coverage" not in p["loaded"] and "scipy.signal" not in p["loaded"], p
    # an explicit setting is kept
    p = _probe(tmp_path / "b", dict(env, OPENBLAS_NUM_THREADS="2"))
    assert p["blas"] == "2", p

"""Campaigns (tow-sil campaign): file validation, the draws of run i, the same rows on any cluster,
failures as rows, --resume after a kill, reproduction commands.  Short runs (sim.duration_s 0.3 s)."""
import json
import math
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from tow_runtime.config import ConfigError
from tow_sim.campaign import engine as E
from tow_sim.campaign.spec import load_campaign

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASE1 = os.path.join(ROOT, "config", "scenarios", "case1_lateral_maneuver.yaml")
TOW_SIL = [sys.executable, "-m", "tow_sim.cli"]
TIMING = {"wall_time_s", "run_wall_s", "eval_s", "worker", "rss_MB", "bag"}

CAMPAIGN = f"""
name: small
base: {CASE1}
set: {{sim.duration_s: 0.3}}
runs: 2
seed: 11
sweep: {{cable.length_m: [45.0, 50.0]}}
dispersions:
  vehicle.mass_kg: {{dist: normal, sd_rel: 0.03}}
  vehicle.inertia_kg_m2[0]: {{dist: uniform, rel: 0.1}}
  flow.wind_ned_mps[1]: {{dist: truncnormal, mean: 0.0, sd: 2.0, low: -3.0, high: 3.0}}
  sensors.rate_gyro.noise_std_radps: {{dist: choice, values: [0.0, 0.002]}}
metrics: [peak_tension_tug_N, final_phi_t_deg, max_cmd_rudder_deg]
keep_bags: none
timeout_s: 60
"""


def _write(tmp, text, name="c.yaml"):
    p = tmp / name
    p.write_text(text)
    return str(p)


def _same_rows(a, b, skip=()):
    assert [r["index"] for r in a] == [r["index"] for r in b]
    for x, y in zip(a, b):
        if x["index"] in skip:
            continue
        for k in set(x) | set(y):
            if k in TIMING:
                continue
            vx, vy = x.get(k), y.get(k)
            if k == "command":
                vx, vy = (re.sub(r"--out \S+", "", v) for v in (vx, vy))
            if isinstance(vx, float) and isinstance(vy, float) and math.isnan(vx) and math.isnan(vy):
                continue
            assert vx == vy, (x["index"], k, vx, vy)


def _table(out):
    import pyarrow.parquet as pq

    return pq.read_table(os.path.join(out, E.RESULTS_PARQUET)).to_pylist()


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    d = tmp_path_factory.mktemp("camp")
    path = _write(d, CAMPAIGN)
    out = str(d / "serial")
    s = E.run_campaign(load_campaign(path), out, workers=0, progress=False)
    assert s["rows"] == 4 and s["counts"]["pass"] == 4, s
    return path, out, _table(out)


# --------------------------------------------------------------------------- the file
BAD = [
    ("colour: red\n", "colour", "unknown key"),
    ("runs: 0\n", "runs", ">= 1"),
    ("keep_bags: some\n", "keep_bags", "one of"),
    ("dispersions: {vehicle.mass_kg: {dist: normal}}\n", "dispersions.vehicle.mass_kg.sd", "exactly one of sd or sd_rel"),
    ("dispersions: {vehicle.mass_kg: {dist: normal, sd: 1, sd_rel: 0.1}}\n", "sd", "exactly one"),
    ("dispersions: {vehicle.mass_kg: {dist: gamma, sd: 1}}\n", "dispersions.vehicle.mass_kg.dist", "one of"),
    ("dispersions: {vehicle.mass_kg: {dist: uniform, low: 2, high: 1}}\n", "high", "> low"),
    ("dispersions: {vehicle.mass_kg: {dist: uniform, low: 1, high: 2, sd: 3}}\n", "sd", "not a parameter of uniform"),
    ("dispersions: {vehicle.mass_kg: {dist: normal, sd: .nan}}\n", "sd", "finite"),
    ("dispersions: {vehicle.weight_kg: {dist: normal, sd: 1}}\n", "dispersions.vehicle.weight_kg", "not a key"),
    ("dispersions: {sim.integrator: {dist: normal, sd: 1}}\n", "dispersions.sim.integrator", "numeric"),
    ("dispersions: {vehicle.mass_kg: {dist: normal, mean: -5, sd: 1}}\n", "dispersions.vehicle.mass_kg", "> 0"),
    ("dispersions: {sim.integrator: {dist: choice, values: [rk4, leapfrog]}}\n", "dispersions.sim.integrator", "one of"),
    ("sweep: {cable.length_m: [50, -1]}\n", "sweep.cable.length_m[1]", "> 0"),
    ("sweep: {cable.length_m: []}\n", "sweep.cable.length_m", "non-empty"),
    ("sweep: {vehicle.mass_kg: [30]}\ndispersions: {vehicle.mass_kg: {dist: normal, sd: 1}}\n",
     "dispersions.vehicle.mass_kg", "either swept or dispersed"),
    ("metrics: [phi_t_within_s, happiness]\n", "metrics[1]", "unknown metric"),
    ("set: {sim.duration_s: -1}\n", "base", "does not load"),
    ("expect: [{id: x, signal: happiness, max: 1}]\n", "expect[0].signal", "unknown signal"),
    ("expect: [{id: starts_behind_p, signal: tension_tug_N, max: 1}]\n", "expect[0].id", "duplicate id"),
    ("expect: [{id: late, signal: tension_tug_N, from_s: 30.0, max: 1}]\n", "expect[0].from_s", "beyond sim.duration_s"),
    ("set: {'vehicle.inertia_kg_m2[5]': 1}\n", "base", "no [5]"),
]


@pytest.mark.parametrize("extra,key,text", BAD)
def test_bad_campaign_file_exits_2_with_one_line(tmp_path, capsys, extra, key, text):
    base = "\n".join(l for l in CAMPAIGN.strip().splitlines()
                     if not l.startswith(("  ", "dispersions", "sweep", "metrics", "set", "runs", "keep_bags")))
    path = _write(tmp_path, base + "\n" + extra)
    with pytest.raises(ConfigError) as ei:
        load_campaign(path)
    msg = str(ei.value)
    assert "\n" not in msg and msg.startswith(path) and key in msg and text in msg, msg
    from tow_sim.cli import main

    assert main(["campaign", path, "--out", str(tmp_path / "o"), "--workers", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0], err
    assert not os.path.exists(tmp_path / "o")          # nothing ran, nothing written


def test_missing_base_and_resume_into_another_campaign(tmp_path, small, capsys):
    path = _write(tmp_path, CAMPAIGN.replace(CASE1, "nowhere.yaml"))
    with pytest.raises(ConfigError, match="base: scenario file not found"):
        load_campaign(path)
    # a directory holding another campaign's rows is not overwritten or mixed
    other = _write(tmp_path, CAMPAIGN.replace("seed: 11", "seed: 12"), "other.yaml")
    from tow_sim.cli import main

    assert main(["campaign", other, "--out", small[1], "--workers", "0", "--resume"]) == 2
    assert "another campaign" in capsys.readouterr().err
    assert main(["campaign", small[0], "--out", small[1], "--workers", "0"]) == 2   # rows there: --resume or another --out
    assert "--resume" in capsys.readouterr().err


# --------------------------------------------------------------------------- the draws
def test_run_parameters_come_from_seed_and_index_alone(small):
    c1, c2 = load_campaign(small[0]), load_campaign(small[0])
    assert len(c1) == 4
    p = [c1.params(i) for i in (3, 0, 2, 1)]
    q = [c2.params(i) for i in (0, 1, 2, 3)]
    assert {x.index: (x.seed, x.values, x.overrides) for x in p} == {x.index: (x.seed, x.values, x.overrides) for x in q}
    # common random numbers: grid points 0 and 1 see the same dispersed values and seed per replicate
    for r in range(2):
        a, b = c1.params(r), c1.params(2 + r)
        assert (a.seed, a.replicate) == (b.seed, b.replicate)
        assert a.values["cable.length_m"] == 45.0 and b.values["cable.length_m"] == 50.0
        assert {k: v for k, v in a.values.items() if k != "cable.length_m"} == \
               {k: v for k, v in b.values.items() if k != "cable.length_m"}
    assert c1.params(0).seed != c1.params(1).seed
    # the table holds what params() says
    rows = small[2]
    for r in rows:
        pr = c1.params(r["index"])
        assert r["seed"] == pr.seed and all(r[k] == v for k, v in pr.values.items())


def test_distributions_sample_what_they_say(tmp_path):
    text = f"""name: d
base: {CASE1}
runs: 4000
seed: 3
dispersions:
  vehicle.mass_kg: {{dist: normal, sd_rel: 0.1}}
  vehicle.inertia_kg_m2[0]: {{dist: uniform, rel: 0.5}}
  vehicle.inertia_kg_m2[1]: {{dist: truncnormal, sd: 10.0, low: 10.0, high: 12.0}}
  sim.integrator: {{dist: choice, values: [rk4, euler], weights: [3, 1]}}
"""
    c = load_campaign(_write(tmp_path, text))
    base = c.base_cfg.vehicle
    v = [c.params(i).values for i in range(len(c))]
    m = np.array([x["vehicle.mass_kg"] for x in v])
    assert abs(m.mean() - base.mass_kg) < 4 * 0.1 * base.mass_kg / math.sqrt(len(m))
    assert abs(m.std() / (0.1 * base.mass_kg) - 1) < 0.05
    u = np.array([x["vehicle.inertia_kg_m2[0]"] for x in v])
    I0 = base.inertia_kg_m2[0]
    assert u.min() >= 0.5 * I0 and u.max() <= 1.5 * I0 and abs(u.mean() / I0 - 1) < 0.02
    t = np.array([x["vehicle.inertia_kg_m2[1]"] for x in v])
    assert t.min() >= 10.0 and t.max() <= 12.0
    # sd 10 around the base (~10.5) over [10, 12]: nearly flat, mean near 11
    assert abs(t.mean() - 11.0) < 0.1
    f = np.mean([x["sim.integrator"] == "rk4" for x in v])
    assert abs(f - 0.75) < 0.03
    # the seeds are distinct
    assert len({c.params(i).seed for i in range(200)}) == 200


# --------------------------------------------------------------------------- clusters
def test_same_rows_on_a_local_cluster_with_a_crash_row(small, tmp_path):
    """2 workers: rows bit-identical to the serial run; a run that kills its worker is a 'crash'
    row, the other runs go on (the nanny restarts the worker, warmed up again)."""
    import cloudpickle

    import campaign_helpers as H

    cloudpickle.register_pickle_by_value(H)
    out = str(tmp_path / "lc")
    s = E.run_campaign(load_campaign(small[0]), out, workers=2, progress=False, run_fn=H.crash_one)
    rows = _table(out)
    _same_rows(small[2], rows, skip={H.CRASH_INDEX})
    bad = rows[H.CRASH_INDEX]
    assert bad["status"] == "crash" and "worker" in bad["error"] and bad["pass"] is False, bad
    assert bad["command"].startswith("tow-sil run ") and f"--seed {bad['seed']}" in bad["command"]
    assert s["counts"]["crash"] == 1 and s["counts"]["pass"] == 3


def test_a_crash_inside_a_batch_is_the_crash_row_of_its_run_alone(tmp_path):
    """Six runs on two workers, so the first tasks are batches of two runs (batch_size(6, 2) = 2);
    run 0, the first of its batch, kills its worker: it is run again on its own (and is the
    crash row), its batch's other run goes back to the queue; every other row is the serial
    row.  (Two workers: the campaign goes on while the nanny restarts the dead one.)"""
    import cloudpickle

    import campaign_helpers as H

    assert E.batch_size(6, 2) == 2 and E.batch_size(100, 2) == E.BATCH_MAX and E.batch_size(3, 2) == 1
    path = _write(tmp_path, CAMPAIGN.replace("runs: 2", "runs: 3"))
    ref = str(tmp_path / "serial")
    E.run_campaign(load_campaign(path), ref, workers=0, progress=False)
    cloudpickle.register_pickle_by_value(H)
    out = str(tmp_path / "b")
    s = E.run_campaign(load_campaign(path), out, workers=2, progress=False, run_fn=H.crash_first)
    rows = _table(out)
    _same_rows(_table(ref), rows, skip={0})
    assert rows[0]["status"] == "crash" and "worker" in rows[0]["error"], rows[0]
    assert s["counts"]["crash"] == 1 and s["counts"]["pass"] == 5


def test_same_rows_on_a_hand_started_cluster(small, tmp_path):
    """`dask scheduler` + `dask worker` started by hand on 127.0.0.1, --scheduler ADDRESS."""
    env = dict(os.environ, DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES="0")
    dask = os.path.join(os.path.dirname(sys.executable), "dask")
    sf = str(tmp_path / "scheduler.json")
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--dashboard-address", "127.0.0.1:0", "--scheduler-file", sf], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, start_new_session=True)]
    try:
        t0 = time.monotonic()
        while not os.path.exists(sf) and time.monotonic() - t0 < 60:
            time.sleep(0.1)
        time.sleep(0.2)
        addr = json.load(open(sf))["address"]
        assert addr.startswith("tcp://127.0.0.1:"), addr
        procs.append(subprocess.Popen([dask, "worker", addr, "--host", "127.0.0.1", "--nworkers", "2",
                                       "--nthreads", "1", "--no-dashboard",
                                       "--dashboard-address", "127.0.0.1:0", "--nanny-port", "0"], env=env,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True))
        out = str(tmp_path / "hand")
        r = subprocess.run(TOW_SIL + ["campaign", small[0], "--out", out, "--scheduler", addr, "--no-report"],
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        assert "4/4 rows" in r.stdout and "scheduler " + addr in r.stderr
        rows = _table(out)
        _same_rows(small[2], rows)
        assert all(w.startswith("tcp://127.0.0.1:") for w in (x["worker"] for x in rows))
        # every socket the scheduler and the workers listen on is on loopback
        import psutil

        pids = set()
        for p in procs:
            pp = psutil.Process(p.pid)
            pids |= {pp.pid} | {c.pid for c in pp.children(recursive=True)}
        listen = [c.laddr for c in psutil.net_connections("inet") if c.pid in pids and c.status == psutil.CONN_LISTEN]
        assert listen and all(a.ip == "127.0.0.1" for a in listen), listen
    finally:
        for p in reversed(procs):
            with __import__("contextlib").suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)


# --------------------------------------------------------------------------- failures as rows
def test_failing_runs_are_rows_with_their_error(tmp_path):
    """A draw outside a key's range (config error), the wall-clock limit: rows, not lost runs."""
    text = f"""name: failing
base: {CASE1}
set: {{sim.duration_s: 0.3}}
runs: 6
seed: 5
dispersions:
  vehicle.mass_kg: {{dist: uniform, low: -40.0, high: 60.0}}
keep_bags: failed
"""
    c = load_campaign(_write(tmp_path, text))
    out = str(tmp_path / "o")
    E.run_campaign(c, out, workers=0, progress=False)
    rows = _table(out)
    assert len(rows) == 6
    neg = [r for r in rows if r["vehicle.mass_kg"] <= 0]
    assert neg and all(r["status"] == "error" and "vehicle.mass_kg" in r["error"] and "> 0" in r["error"]
                       for r in neg), neg
    assert all(r["status"] == "pass" and r["error"] is None for r in rows if r["vehicle.mass_kg"] > 0)
    # the wall-clock limit, checked every tick
    c2 = load_campaign(_write(tmp_path, text.replace("runs: 6", "runs: 1").replace("0.3}", "5.0}")
                              .replace("low: -40.0", "low: 29.0") + "timeout_s: 0.05\n", "t.yaml"))
    out2 = str(tmp_path / "t")
    E.run_campaign(c2, out2, workers=0, progress=False)
    (r,) = _table(out2)
    assert r["status"] == "timeout" and "wall-clock limit of 0.05 s" in r["error"], r
    assert r["sim_time_s"] < 5.0
    assert os.path.exists(r["bag"])                       # a failed run keeps its (readable) bag


def test_resume_after_a_kill_completes_without_repeating_rows(small, tmp_path):
    out = str(tmp_path / "killed")
    text = open(small[0]).read().replace("sim.duration_s: 0.3", "sim.duration_s: 0.6")
    path = _write(tmp_path, text, "k.yaml")
    p = subprocess.Popen(TOW_SIL + ["campaign", path, "--out", out, "--workers", "0", "--no-report"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    jl = os.path.join(out, E.RESULTS_JSONL)
    t0 = time.monotonic()
    while time.monotonic() - t0 < 120:
        if os.path.exists(jl) and len(open(jl).read().splitlines()) >= 2:
            break
        time.sleep(0.05)
    os.killpg(p.pid, signal.SIGKILL)
    p.wait()
    n_before = len(E.read_journal(out))
    assert 2 <= n_before < 4, n_before
    r = subprocess.run(TOW_SIL + ["campaign", path, "--out", out, "--workers", "0", "--resume", "--no-report"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert f"({4 - n_before} run now" in r.stdout, r.stdout
    # not a terminal: plain progress lines (done, failed, rate, ETA)
    assert re.search(r"small: \d+/\d+ done, \d+ failed, [\d.]+ runs/s, ETA \d+ s", r.stderr), r.stderr
    lines = [json.loads(l) for l in open(jl) if l.strip()]
    assert sorted(l["index"] for l in lines) == [0, 1, 2, 3]      # each row once
    ref = str(tmp_path / "ref")
    E.run_campaign(load_campaign(path), ref, workers=0, progress=False)
    _same_rows(_table(ref), _table(out))


def test_limit_then_resume(small, tmp_path, capsys):
    from tow_sim.cli import main

    out = str(tmp_path / "lim")
    assert main(["campaign", small[0], "--out", out, "--workers", "0", "--limit", "3", "--quiet", "--no-report"]) == 0
    assert "1 of 4 rows not run yet" in capsys.readouterr().err
    assert sorted(E.read_journal(out)) == [0, 1, 2]
    assert main(["campaign", small[0], "--out", out, "--workers", "0", "--resume", "--quiet", "--no-report"]) == 0
    _same_rows(small[2], _table(out))


def test_reproduction_command_gives_the_rows_metrics(small, tmp_path):
    from tow_sim.analysis.run import classify, load_run
    from tow_sim.analysis.runmetrics import METRIC_KEYS, run_metrics

    row = small[2][3]
    cmd = row["command"].split()
    assert cmd[:2] == ["tow-sil", "run"]
    i = cmd.index("--out")
    cmd[i + 1] = str(tmp_path / "repro")
    import shlex

    argv = shlex.split(" ".join(cmd))
    r = subprocess.run(TOW_SIL + argv[1:] + ["--quiet"], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    run = load_run(str(tmp_path / "repro"))
    ms = {m.key: m.value for m in run_metrics(run, classify(run))}
    for k in ("peak_tension_tug_N", "final_phi_t_deg", "max_cmd_rudder_deg"):
        assert ms[k] == row[k], (k, ms[k], row[k])          # bit for bit
    # every numeric metric the report emits is in the catalogue a campaign validates against
    num = {m.key for m in run_metrics(run, {"maneuver", "roll", "nz_step", "retrieval"})
           if isinstance(m.value, (int, float)) and not isinstance(m.value, bool)}
    assert num <= set(METRIC_KEYS), num - set(METRIC_KEYS)


@pytest.mark.parametrize("name,n", [("case1_dispersion.yaml", 100), ("cable_length_speed_sweep.yaml", 25)])
def test_shipped_campaigns_validate(name, n):
    c = load_campaign(os.path.join(ROOT, "config", "campaigns", name))
    assert len(c) == n
    p = c.params(n - 1)
    from tow_sim.core.config import load_scenario

    load_scenario(c.base_path, list(p.overrides))        # the last run's scenario loads


def test_criteria_columns_and_the_verdict_of_the_reproduction_command(tmp_path):
    """The campaign's expect: (added to the scenario's) gives per-criterion measured / margin / pass
    columns through the verdict core; the row's command makes tow-sil run store the same verdict."""
    text = f"""name: judged
base: {CASE1}
set: {{sim.duration_s: 0.3}}
runs: 2
seed: 9
dispersions: {{vehicle.mass_kg: {{dist: normal, sd_rel: 0.02}}}}
expect:
  - {{id: tension_cap, signal: tension_tug_N, max: 1.0}}
  - {{id: level, signal: phi_t_deg, within: [-1.0, 1.0]}}
metrics: [peak_tension_tug_N]
keep_bags: none
"""
    c = load_campaign(_write(tmp_path, text))
    out = str(tmp_path / "o")
    E.run_campaign(c, out, workers=0, progress=False)
    rows = _table(out)
    for r in rows:
        assert r["status"] == "fail" and r["pass"] is False
        assert r["expect.tension_cap.pass"] is False and r["expect.tension_cap.measured"] > 1.0
        assert r["expect.tension_cap.margin"] < 0
        assert r["expect.tension_cap.measured"] == r["peak_tension_tug_N"]
        assert r["expect.level.pass"] is True and r["expect.level.margin"] > 0
        assert r["expect.on_the_cable_sphere.pass"] is True          # the scenario's own
        assert r["expect.phi_t_45_by_12s.pass"] is None              # beyond the shortened run: skipped
    import shlex

    argv = shlex.split(rows[1]["command"])
    argv[argv.index("--out") + 1] = str(tmp_path / "repro")
    r = subprocess.run(TOW_SIL + argv[1:] + ["--quiet"], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    v = json.load(open(tmp_path / "repro" / "summary.json"))["verdict"]
    got = {x["id"]: x for x in v["criteria"]}
    assert v["status"] == "fail"
    for cid in ("tension_cap", "level", "on_the_cable_sphere"):
        assert got[cid]["passed"] == rows[1][f"expect.{cid}.pass"]
        assert got[cid]["margin"] == rows[1][f"expect.{cid}.margin"]
    page = __import__("tow_sim.campaign.report", fromlist=["write_report"]).write_report(out)
    html = open(page).read()
    assert "tension_cap" in html and "[0, 0.658]" in html        # 0 of 2 passed: Wilson [0, 0.658]


def test_local_cluster_listens_on_loopback_only():
    import psutil

    with E.cluster(1, warm=False) as client:
        assert client.scheduler.address.startswith("tcp://127.0.0.1:")
        me = psutil.Process()
        pids = {me.pid} | {c.pid for c in me.children(recursive=True)}
        listen = [c.laddr for c in psutil.net_connections("inet") if c.pid in pids and c.status == psutil.CONN_LISTEN]
    assert listen and all(a.ip == "127.0.0.1" for a in listen), listen


def test_a_run_stuck_where_the_tick_check_cannot_see_it_is_a_timeout_row(tmp_path):
    """The watchdog: a run stuck (in compiled code, here a sleep) past 2 x timeout_s + grace has
    its worker restarted and becomes a 'timeout' row; the other runs are unaffected (run 1 is the
    second of a batch of two: the watchdog times each run, not the batch)."""
    import cloudpickle

    import campaign_helpers as H

    cloudpickle.register_pickle_by_value(H)
    text = CAMPAIGN.replace("timeout_s: 60", "timeout_s: 3")
    c = load_campaign(_write(tmp_path, text))
    out = str(tmp_path / "o")
    t0 = time.monotonic()
    s = E.run_campaign(c, out, workers=1, progress=False, run_fn=H.hang_one, watchdog_grace_s=2.0)
    rows = _table(out)
    assert [r["status"] for r in rows] == ["pass", "timeout", "pass", "pass"], rows
    assert "its worker was restarted" in rows[1]["error"]
    assert s["counts"]["timeout"] == 1 and time.monotonic() - t0 < 120


def test_fault_times_and_magnitudes_can_be_dispersed(tmp_path):
    text = f"""name: faults
base: {CASE1}
runs: 3
seed: 2
set:
  faults: [{{id: gyro_bias, target: sensors.imu.gyro, kind: bias, axis: p, start_s: 5.0, value: 0.01}}]
dispersions:
  faults[0].start_s: {{dist: uniform, low: 3.0, high: 8.0}}
  faults[0].value: {{dist: normal, sd: 0.005}}
"""
    c = load_campaign(_write(tmp_path, text))
    from tow_sim.core.config import load_scenario

    for i in range(3):
        p = c.params(i)
        cfg = load_scenario(c.base_path, list(p.overrides))
        f = cfg.faults[0]
        assert 3.0 <= f.start_s <= 8.0 and f.start_s == p.values["faults[0].start_s"]
        assert f.value == p.values["faults[0].value"]


def test_an_unreachable_scheduler_exits_2_with_one_line(small, tmp_path, monkeypatch, capsys):
    from tow_sim.cli import main

    monkeypatch.setenv("TOW_SIL_SCHEDULER_TIMEOUT", "3s")
    assert main(["campaign", small[0], "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:9"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot reach the Dask scheduler at tcp://127.0.0.1:9" in err[0], err


def test_a_cluster_without_workers_stops_the_campaign_instead_of_waiting(small, tmp_path, monkeypatch):
    """A cluster that has (or is left with) no worker - a nanny that could not restart its
    worker under load, a remote cluster scaled to zero - used to be waited for forever (once 25
    minutes in a -n 2 test run at load 13-20).  After NO_WORKER_LIMIT_S without any worker the
    campaign stops: the rows done stand, `interrupted` says why, --resume runs the rest."""
    from distributed import LocalCluster

    monkeypatch.setattr(E, "NO_WORKER_LIMIT_S", 2.0)
    import threading

    out: dict = {}
    with LocalCluster(n_workers=0, processes=True, host="127.0.0.1", dashboard_address=None) as lc:
        th = threading.Thread(target=lambda: out.update(s=E.run_campaign(
            load_campaign(small[0]), str(tmp_path / "none"), scheduler=lc.scheduler_address,
            progress=False, log=lambda m: None)), daemon=True)
        th.start()
        th.join(120.0)            # the 2 s limit, not forever (generous: a loaded machine)
        assert not th.is_alive(), "the campaign waited for a worker that never comes"
    s = out["s"]
    assert s["interrupted"] and "no Dask worker for 2 s" in s["interrupted"], s
    assert s["rows"] == 0 and s["missing"] == 4

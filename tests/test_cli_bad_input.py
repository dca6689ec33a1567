"""Bad input to tow-sil exits 2 with one line naming the file or option, and nothing is lost
(issue 10): unreadable scenarios, bad options, outputs that cannot be written or that already
hold results (refused unless --overwrite), bags that are empty, not MCAP or cut short.

Every case is caused for real (a directory, random bytes, 200000 nested brackets, a read-only
file system mounted in a private mount namespace, a truncated bag) through the ``tow-sil``
command line in a subprocess.
"""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
TRIM = str(REPO / "config" / "scenarios" / "towed_trim.yaml")


def tow_sil(*args, cwd=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "tow_sim.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=cwd or str(REPO))


def one_line_error(r, *needles):
    """Exit 2, exactly one line on stderr (no traceback), naming what is wrong."""
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, r.stderr[-2000:]
    assert "Traceback" not in r.stderr
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


# ----------------------------------------------------------------------------- scenario files
def test_scenario_that_is_a_directory(tmp_path):
    one_line_error(tow_sil("run", tmp_path, "--mode", "headless", "--out", tmp_path / "o"),
                   str(tmp_path), "directory")
    (tmp_path / "inc.yaml").write_text("include: sub\n")
    (tmp_path / "sub").mkdir()
    one_line_error(tow_sil("trim", tmp_path / "inc.yaml"), "inc.yaml", "directory")


def test_scenario_that_is_not_utf8_text(tmp_path):
    f = tmp_path / "r.yaml"
    f.write_bytes(os.urandom(2 << 20))
    one_line_error(tow_sil("run", f, "--mode", "headless", "--out", tmp_path / "o"),
                   "r.yaml", "not a UTF-8 text file")


def test_scenario_nested_too_deeply(tmp_path):
    f = tmp_path / "deep.yaml"
    f.write_text("[" * 200000 + "\n")
    one_line_error(tow_sil("trim", f), "deep.yaml", "nested too deeply")


# ----------------------------------------------------------------------------- options
def test_negative_seed_is_refused_before_anything_is_written(tmp_path):
    out = tmp_path / "o"
    one_line_error(tow_sil("run", TRIM, "--mode", "headless", "--out", out, "--seed", "-1"),
                   "--seed")
    assert not out.exists()


def test_set_of_an_unknown_section_names_set_not_the_file():
    line = one_line_error(tow_sil("trim", TRIM, "--set", "bogus.x=1"), "--set", "bogus",
                          "unknown key")
    assert "towed_trim.yaml" not in line


def test_inverted_reel_bounds_name_both_values():
    one_line_error(tow_sil("trim", TRIM, "--set", "reel.min_length_m=60",
                           "--set", "reel.max_length_m=50"),
                   "max_length_m", "min_length_m = 60.0", "max_length_m = 50.0")


@pytest.mark.skipif(shutil.which("unshare") is None, reason="needs unshare(1)")
def test_out_on_a_read_only_file_system_fails_before_simulating(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    probe = subprocess.run(["unshare", "-m", "true"], capture_output=True)
    if probe.returncode != 0:
        pytest.skip("no private mount namespace here")
    cmd = (f"mount -t tmpfs -o ro,size=1m tmpfs {ro} && exec {sys.executable} -m tow_sim.cli "
           f"run {TRIM} --mode lockstep --out {ro}/run --set sim.duration_s=60")
    r = subprocess.run(["unshare", "-m", "sh", "-c", cmd], capture_output=True, text=True,
                       timeout=300, cwd=str(REPO))
    one_line_error(r, f"--out {ro}/run", "Read-only file system")


# ----------------------------------------------------------------------------- overwrite
def test_out_holding_a_run_is_not_overwritten_without_overwrite(tmp_path):
    out = tmp_path / "run"
    args = ("run", TRIM, "--mode", "headless", "--out", out, "--quiet", "--set", "sim.duration_s=0.1")
    assert tow_sil(*args).returncode == 0
    before = {f: (out / f).read_bytes() for f in ("summary.json", "run.mcap")}
    one_line_error(tow_sil(*args), str(out), "already holds a run", "--overwrite")
    assert {f: (out / f).read_bytes() for f in before} == before       # nothing replaced
    r = tow_sil(*args, "--overwrite")
    assert r.returncode == 0, r.stderr
    assert (out / "summary.json").exists()


def test_other_writers_refuse_to_overwrite(tmp_path):
    rep = tmp_path / "rep"
    rep.mkdir()
    (rep / "index.html").write_text("an earlier report")
    bag = tmp_path / "b.mcap"
    bag.write_bytes(b"")
    # report: the bag is checked first (empty), then the output
    one_line_error(tow_sil("report", bag, "--out", rep), "b.mcap", "empty")
    table = tmp_path / "t.json"
    table.write_text("{}")
    one_line_error(tow_sil("trim-table", TRIM, "--out", table), str(table), "already exists")
    assert table.read_text() == "{}"
    plots = tmp_path / "plots"
    plots.mkdir()
    (plots / "bode_roll.png").write_bytes(b"x")
    one_line_error(tow_sil("margins", TRIM, "--plots", plots), "--plots", "already holds")
    sb = tmp_path / "sb"
    sb.mkdir()
    (sb / "stability_boundary.csv").write_text("x")
    one_line_error(tow_sil("stability-boundary", REPO / "config" / "scenarios" / "stability_model.yaml",
                           "--lengths", "1", "--speeds", "8", "45", "--out", sb), "already holds")


# ----------------------------------------------------------------------------- bags
@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    d = tmp_path_factory.mktemp("bags")
    r = tow_sil("run", TRIM, "--mode", "headless", "--out", d / "run", "--quiet",
                "--set", "sim.duration_s=2")
    assert r.returncode == 0, r.stderr
    full = (d / "run" / "run.mcap").read_bytes()
    (d / "empty.mcap").write_bytes(b"")
    (d / "junk.mcap").write_bytes(os.urandom(100000))
    (d / "cut.mcap").write_bytes(full[:int(len(full) * 0.7)])
    return d


@pytest.mark.parametrize("name,problem", [("empty.mcap", "empty file"),
                                          ("junk.mcap", "not an MCAP file")])
def test_report_and_play_refuse_a_file_that_is_not_a_bag(bags, tmp_path, name, problem):
    one_line_error(tow_sil("report", bags / name, "--out", tmp_path / "rep"), name, problem)
    assert not (tmp_path / "rep").exists()
    one_line_error(tow_sil("play", bags / name), name, problem)


def test_report_reads_a_cut_short_bag_with_a_warning(bags, tmp_path):
    r = tow_sil("report", bags / "cut.mcap", "--out", tmp_path / "rep")
    assert r.returncode == 0, r.stderr
    warn = [ln for ln in r.stderr.splitlines() if "not finalised" in ln]
    assert len(warn) == 1 and "messages over" in warn[0] and "recover(" in warn[0]
    import json
    man = json.loads((tmp_path / "rep" / "report.json").read_text())
    assert sum(man["runs"][0]["topics"].values()) > 0

"""The HTML pages the bench writes open in a real browser (Debian's chromium, headless) without
console errors, and every image on them decodes: campaign.html, the run report of `tow-sil report`
(here the one campaign.html links for its worst run), and the suite index of `tow-sil test` where
that command exists.  A broken page is caught (the checker can fail)."""
import importlib.util
import os

import pytest

import browser
from tow_sim.campaign import engine as E
from tow_sim.campaign.report import write_report
from tow_sim.campaign.spec import load_campaign

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASE1 = os.path.join(ROOT, "config", "scenarios", "case1_lateral_maneuver.yaml")

pytestmark = pytest.mark.skipif(browser.chromium_path() is None and not os.environ.get("CI"),
                                reason="chromium not installed (make test installs it)")


def test_pages_load_without_console_errors_and_every_image_decodes(tmp_path):
    camp = tmp_path / "c.yaml"
    camp.write_text(f"""name: browser
base: {CASE1}
set: {{sim.duration_s: 1.0}}
runs: 2
seed: 4
sweep: {{cable.length_m: [45.0, 50.0]}}
dispersions:
  vehicle.mass_kg: {{dist: normal, sd_rel: 0.03}}
  flow.wind_ned_mps[1]: {{dist: uniform, low: -2.0, high: 2.0}}
metrics: [peak_tension_tug_N, final_phi_t_deg]
keep_bags: failed
timeout_s: 1.0e-6
""")
    # a wall-clock limit no run meets: every run stops after its first tick, a 'timeout' row
    # whose bag is kept (keep_bags: failed) and gets a run report linked from campaign.html
    out = str(tmp_path / "o")
    c = load_campaign(str(camp))
    E.run_campaign(c, out, workers=0, progress=False)
    page = write_report(out, run_reports=1)
    pages = [page]
    rows = E.read_journal(out)
    kept = [r for r in rows.values() if r.get("bag")]
    assert kept, rows
    rep = os.path.join(os.path.dirname(kept[0]["bag"]), "report", "index.html")
    assert os.path.exists(rep)
    pages.append(rep)
    suite = None
    if importlib.util.find_spec("tow_sim.commands.test") is not None:
        import subprocess
        import sys

        suite_out = tmp_path / "suite"
        smoke = os.path.join(ROOT, "config", "suites", "smoke.yaml")
        r = subprocess.run([sys.executable, "-m", "tow_sim.cli", "test", smoke, "--mode", "headless",
                            "--jobs", "2", "--no-report", "--out", str(suite_out)], capture_output=True, text=True, timeout=600)
        assert r.returncode in (0, 1), r.stderr
        suite = str(suite_out / "index.html")
        pages.append(suite)
    bad = tmp_path / "broken.html"
    bad.write_text("<!DOCTYPE html><html><head><title>broken</title></head><body><img src='missing.png'>"
                   "<script>console.error('boom')</script></body></html>")
    pages.append(str(bad))
    checks = browser.check_pages(pages)
    for p, ch in zip(pages[:-1], checks[:-1]):
        assert ch.errors == [], (p, ch.errors)
        assert ch.bad_images == [], (p, ch.bad_images)
    assert checks[1].images                              # the run report's figures
    assert "campaign browser" in checks[0].title
    assert len(checks[0].images) >= 3                    # histograms, scatter, sweep
    broken = checks[-1]
    assert any("boom" in e for e in broken.errors) and len(broken.bad_images) == 1


def test_devtools_pipe_keeps_the_events_read_with_a_reply():
    """The reply to a command and the page's next events can come in one read (they did under
    load): the events after the reply must be kept for the checks, not dropped.  No browser:
    the pipe's other end is written here."""
    import json
    p = object.__new__(browser._Pipe)
    r_cmd, p.w = os.pipe()            # what send() writes (read back and ignored here)
    p.r, w_out = os.pipe()            # what "chromium" answers
    p.buf, p.next_id, p.events = b"", 0, []
    ev_before = {"method": "Runtime.consoleAPICalled", "params": {"type": "log"}}
    ev_after = {"method": "Runtime.consoleAPICalled", "params": {"type": "error"}}
    os.write(w_out, b"\0".join(json.dumps(m).encode() for m in
                               (ev_before, {"id": 1, "result": {"ok": True}}, ev_after)) + b"\0")
    try:
        assert p.send("Runtime.evaluate", timeout=5.0) == {"ok": True}
        assert p.events == [ev_before, ev_after]
    finally:
        for fd in (r_cmd, p.w, p.r, w_out):
            os.close(fd)

"""tow-sil report: metrics on signals with known answers, geometry, and a rendered report.

The end-to-end part renders one report from a real short headless run (towed_trim, 2 s) and from
synthetic bags written with the contract builders (tow_msgs_py.convert), whose signals have
analytic metrics: a second-order N_z step, an exponential Phi_T approach seen from a tug flying
at 30 deg heading, a damped roll response, and two retrievals (SCAS off growing, SCAS on decaying).
"""
import json
import math
import os

import numpy as np
import pytest
from scipy.optimize import brentq

from tow_sim.analysis import geometry as G
from tow_sim.analysis import metrics as M
from tow_sim.core.types import direction_from_cable_angles

D2R = math.pi / 180


# ----------------------------------------------------------------------------- analytic helpers
def second_order_step(t, zeta, wn):
    """Unit step response of wn^2 / (s^2 + 2 zeta wn s + wn^2), zeta < 1."""
    wd = wn * math.sqrt(1 - zeta ** 2)
    s = zeta * wn
    t = np.asarray(t, float)
    return np.where(t >= 0, 1 - np.exp(-s * t) * (np.cos(wd * t) + s / wd * np.sin(wd * t)), 0.0)


def analytic_step_metrics(zeta, wn, frac=0.02):
    """Overshoot, peak time, 10-90 % rise time and exact settling time of the response above."""
    wd = wn * math.sqrt(1 - zeta ** 2)
    s = zeta * wn
    y = lambda t: float(second_order_step(t, zeta, wn))  # noqa: E731
    overshoot = math.exp(-zeta * math.pi / math.sqrt(1 - zeta ** 2))
    tp = math.pi / wd
    t10 = brentq(lambda t: y(t) - 0.1, 1e-9, tp)
    t90 = brentq(lambda t: y(t) - 0.9, 1e-9, tp)
    # |y - 1| at the extrema t_k = k pi / wd is exp(-s t_k): the last one above the band is k*,
    # and the response enters the band for good between t_k* and the next zero of y - 1.
    k = int(math.floor(-math.log(frac) / s / (math.pi / wd)))
    tk = k * math.pi / wd
    tz = brentq(lambda t: y(t) - 1, tk + 1e-9, tk + math.pi / wd - 1e-9)
    ts = brentq(lambda t: abs(y(t) - 1) - frac, tk, tz)
    return overshoot, tp, t90 - t10, ts


# ----------------------------------------------------------------------------- metrics
@pytest.mark.parametrize("zeta,wn", [(0.235, 17.07), (0.5, 4.0), (0.1, 2.0)])
def test_step_metrics_match_second_order_analytic(zeta, wn):
    t_step, y0, dy = 0.3, -9.8, 2.5
    t = np.arange(0.0, t_step + 16.0 / (zeta * wn), 1e-3)
    y = y0 + dy * second_order_step(t - t_step, zeta, wn)
    os_, tp, tr, ts = analytic_step_metrics(zeta, wn)
    m = M.step_metrics(t, y, t_step)
    assert m.step == pytest.approx(dy, rel=1e-6)
    assert m.overshoot == pytest.approx(os_, abs=2e-5)
    assert m.peak_time == pytest.approx(tp, abs=2e-4)
    assert m.rise_time == pytest.approx(tr, abs=2e-5)
    assert m.settling_time == pytest.approx(ts, abs=2e-5)
    # a coarser grid (100 Hz, what the bags hold) is still within a few ms / 0.1 % of the step
    tc = np.arange(0.0, t[-1], 0.01)
    mc = M.step_metrics(tc, y0 + dy * second_order_step(tc - t_step, zeta, wn), t_step)
    assert mc.overshoot == pytest.approx(os_, abs=1e-3)
    assert mc.settling_time == pytest.approx(ts, abs=2e-3)


def test_step_metrics_negative_step_and_no_overshoot():
    t = np.arange(0, 10, 1e-3)
    tau = 0.4
    y = 5 - 3 * (1 - np.exp(-np.clip(t - 1, 0, None) / tau))          # first order, down by 3
    m = M.step_metrics(t, y, 1.0, y_final=2.0)
    assert m.step == pytest.approx(-3.0)
    assert m.overshoot == 0.0
    assert m.settling_time == pytest.approx(tau * math.log(50), abs=1e-5)
    assert m.rise_time == pytest.approx(tau * math.log(9), abs=1e-5)


def test_settling_time_edge_cases():
    t = np.linspace(0, 10, 1001)
    assert M.settling_time(t, np.zeros_like(t), 0.0, 0.1) == 0.0
    assert math.isnan(M.settling_time(t, t, 0.0, 0.1))              # ends outside: never
    y = np.exp(-t)                                                  # enters 0.05 at ln 20
    assert M.settling_time(t, y, 0.0, 0.05) == pytest.approx(math.log(20), abs=1e-4)
    assert M.settling_time(t, y, 0.0, 0.05, t0=2.0) == pytest.approx(math.log(20) - 2.0, abs=1e-4)
    osc = np.exp(-0.3 * t) * np.cos(2 * t)                           # first entry before settling
    fe = M.first_entry_time(t, osc, 0.0, 0.2)
    st = M.settling_time(t, osc, 0.0, 0.2)
    assert fe == pytest.approx(brentq(lambda x: math.exp(-0.3 * x) * math.cos(2 * x) - 0.2, 0, 1), abs=1e-4)
    assert st > fe + 1.0
    assert math.isnan(M.first_entry_time(t, t + 5, 0.0, 1.0))


def test_growth_ratio_and_amplitude():
    t = np.linspace(0, 10, 5001)
    grow = np.exp(0.2 * t) * np.sin(2 * math.pi * t)
    decay = np.exp(-0.2 * t) * np.sin(2 * math.pi * t)
    assert M.growth_ratio(t, grow, 0, 10, 2.0) == pytest.approx(math.exp(0.2 * 8), rel=0.02)
    assert M.growth_ratio(t, decay, 0, 10, 2.0) == pytest.approx(math.exp(-0.2 * 8), rel=0.02)
    assert M.oscillation_amplitude(t, 3 * np.sin(t), 0, 10) == pytest.approx(3, rel=1e-4)
    v, tp = M.peak_abs(t, -grow)
    assert abs(v) == pytest.approx(np.max(np.abs(grow))) and tp > 9
    assert M.active_interval(t, np.where((t > 2) & (t < 4), 1.0, 0.0), 0.5) == pytest.approx((2.002, 3.998))


# ----------------------------------------------------------------------------- geometry
def test_cable_angles_from_points_in_tug_fixed_axes():
    from tow_sim.core.plant import euler_to_quat, quat_to_matrix
    rng = np.random.default_rng(7)
    for _ in range(50):
        phi_t, theta_t = rng.uniform(-math.pi, math.pi), rng.uniform(0.05, math.pi - 0.05)
        # a banked, pitched tug at any heading: the angles are in its own axes
        q = euler_to_quat(rng.uniform(-0.6, 0.6), rng.uniform(-0.3, 0.3), rng.uniform(-math.pi, math.pi))
        d_t = direction_from_cable_angles(phi_t, theta_t)
        d_ned = quat_to_matrix(q) @ d_t
        P = rng.normal(size=3) * 100
        pts = np.vstack([P, P + 10 * rng.normal(size=3), P + 20 * rng.normal(size=3)])
        pts[-1] = pts[-2] + 7.0 * d_ned
        ph, th = G.cable_angles_from_points(pts, q)
        assert math.remainder(ph - phi_t, 2 * math.pi) == pytest.approx(0, abs=1e-9)
        assert th == pytest.approx(theta_t, abs=1e-9)
        rel = G.cable_in_tug_axes(pts, q)
        assert np.allclose(rel[0], 0) and np.allclose(rel[-1] - rel[-2], 7.0 * d_t)
        assert np.allclose(G.to_tug_axes(pts[-1] - pts[-2], q)[0], 7.0 * d_t)


def test_alpha_beta_and_specific_force():
    a, b = G.alpha_beta(np.array([[100.0, 0, 100 * math.tan(0.1)], [100.0, 10.0, 0.0]]))
    assert a[0] == pytest.approx(0.1) and b[0] == 0.0
    assert b[1] == pytest.approx(math.asin(10 / math.hypot(100, 10)))
    from tow_msgs_py import frames as F
    th = 0.3
    q = F.quat_from_euler(0.0, th, 1.0)                        # unaccelerated, pitched up, any heading
    f = G.specific_force_body(np.zeros((1, 3)), q[None, :])[0]
    assert f == pytest.approx([9.80665 * math.sin(th), 0.0, -9.80665 * math.cos(th)])


# ----------------------------------------------------------------------------- synthetic bags
RATE = 50                                             # synthetic bags: 50 Hz
ZETA, WN, NZ_T, NZ_STEP = 0.3, 12.0, 0.5, 9.80665     # N_z step: +1 g at 0.5 s
PHI_TAU, PHI_T0, PSI_TUG = 2.0, 1.0, 30 * D2R         # Phi_T: 45 deg (1 - exp(-(t-1)/2))
ROLL_A, ROLL_S, ROLL_W, ROLL_T0 = 5 * D2R, 2.0, 6.0, 0.5


def _write_synthetic(dirpath, scenario, T, *, phi=None, fz=None, phit=None, reel=None, rates=None,
                     status=None, commands=(), summary=None, cable_angle_topic=True, psi=0.0,
                     vg_offset=0.0):
    """A run directory with run.mcap (every truth and sensor topic) and summary.json."""
    from tow_msgs_py import convert as C
    from tow_msgs_py import frames as F
    from tow_msgs_py import topics as TP
    from tow_msgs_py.bag import BagWriter

    os.makedirs(dirpath, exist_ok=True)
    V, L0, TH = 100.0, 50.0, 30 * D2R
    c, s = math.cos(psi), math.sin(psi)
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    cmd_at = {int(round(tc * RATE)): m for tc, m in commands}
    with BagWriter(os.path.join(dirpath, "run.mcap"), custom_data={"scenario": scenario}) as w:
        for k in range(int(round(T * RATE)) + 1):
            t = k / RATE
            tn = C.tick_ns(k, RATE)
            tug_pos = Rz @ np.array([V * t, 0.0, -1000.0])
            vel = Rz @ np.array([V, 0.0, 0.0])
            qt = F.quat_from_euler(0.0, 0.0, psi)
            w.write(TP.TUG_ODOM, C.odometry_msg(tn, tug_pos, vel, qt, np.zeros(3),
                                                child_frame_id=TP.TUG_BASE), tn)
            P = tug_pos + Rz @ np.array([-5.0, 0.0, 1.0])
            L, Ld = reel(t) if reel else (L0, 0.0)
            d_ned = Rz @ direction_from_cable_angles(phit(t) if phit else 0.0, TH)
            nodes = P + np.outer(np.linspace(1.0, 0.2, 5), d_ned) * L   # core order: vehicle first
            ph = phi(t) if phi else 0.0
            pqr = np.array(rates(t)) if rates else np.zeros(3)
            qv = F.quat_from_euler(ph, 0.02, psi)
            f_body = np.array([0.0, 0.0, fz(t) if fz else -9.80665])
            acc = F.quat_to_rotmat(qv) @ f_body + np.array([0, 0, 9.80665])
            w.write(TP.TARGET_ODOM, C.odometry_msg(tn, nodes[0], vel, qv, pqr), tn)
            w.write(TP.TARGET_ACCEL, C.accel_msg(tn, acc, np.zeros(3)), tn)
            w.write(TP.CABLE_TENSION, C.wrench_msg(tn, d_ned * (150 + 10 * math.sin(t))), tn)
            w.write(TP.REEL_STATE, C.reel_state_msg(tn, L, Ld), tn)
            defl = np.array([0.01 * math.sin(3 * t), 0.03 + 0.01 * (t > 1), -0.005 * t])
            w.write(TP.TARGET_SURFACES, C.surfaces_msg(tn, defl), tn)
            w.write(TP.SURFACE_CMD, C.surface_cmd_msg(tn, defl * 1.02), tn)
            w.write(TP.SENSOR_IMU, C.imu_msg(tn, pqr, f_body), tn)
            w.write(TP.SENSOR_VERTICAL_GYRO, C.vertical_gyro_msg(tn, ph + vg_offset, 0.02), tn)
            w.write(TP.SENSOR_TENSION, C.wrench_msg(tn, np.array([-150.0, 0, 20]), frame_id=TP.TUG_BASE), tn)
            if cable_angle_topic:
                w.write(TP.SENSOR_CABLE_ANGLE, C.cable_angle_msg(tn, phit(t) if phit else 0.0, TH), tn)
            if k % 2 == 0:
                w.write(TP.CABLE_POINTS, C.cable_points_msg(tn, P, nodes, qv), tn)
            if status and k % 5 == 0:
                w.write(TP.AUTOPILOT_STATUS, C.diagnostic_array_msg(
                    tn, [{"name": "tow_autopilot", "level": "OK", "values": status(t)}]), tn)
            if k in cmd_at:
                w.write(TP.AUTOPILOT_COMMAND, cmd_at[k], tn)
    summ = {"scenario": scenario, "mode": "headless", "ok": True, "rejected_commands": 0}
    summ.update(summary or {})
    with open(os.path.join(dirpath, "summary.json"), "w") as fh:
        json.dump(summ, fh)
    return dirpath


def _retrieval_reel(t):
    """50 m -> 1 m over 0.5..5.5 s (rate -9.8 (1 - cos 2 pi tau) m/s, tau = (t - 0.5) / 5)."""
    if t < 0.5:
        return 50.0, 0.0
    if t > 5.5:
        return 1.0, 0.0
    tau = (t - 0.5) / 5.0
    rate = -9.8 * (1 - math.cos(2 * math.pi * tau))
    length = 50.0 - 9.8 * ((t - 0.5) - 5.0 / (2 * math.pi) * math.sin(2 * math.pi * tau))
    return length, rate


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """One report from a real 2 s headless run and six synthetic runs, via the CLI.  Built once
    per session: pytest-xdist workers share it through a locked directory."""
    import fcntl
    if os.environ.get("PYTEST_XDIST_WORKER"):
        shared = tmp_path_factory.getbasetemp().parent / "report_shared"
        shared.mkdir(exist_ok=True)
        with open(shared / "lock", "w") as lk:
            fcntl.flock(lk, fcntl.LOCK_EX)
            if not (shared / "done").exists():
                _build_report(shared)
                (shared / "done").write_text("ok")
        root = shared
    else:
        root = tmp_path_factory.mktemp("report")
        _build_report(root)
    out = root / "out"
    with open(out / "report.json") as fh:
        manifest = json.load(fh)
    with open(root / "trim" / "summary.json") as fh:
        real_summary = json.load(fh)
    return {"out": out, "manifest": manifest, "real_summary": real_summary}


def _build_report(root):
    from tow_msgs_py import convert as C
    from tow_sim.cli import main
    from tow_sim.core.config import load_scenario
    from tow_sim.headless import run_headless

    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    cfg = load_scenario(os.path.join(here, "config/scenarios/towed_trim.yaml"), ["sim.duration_s=2"])
    real = str(root / "trim")
    run_headless(cfg, real, progress=False)

    nz = _write_synthetic(
        root / "nz", "pitch_nz_step", 3.0,
        fz=lambda t: -9.80665 + NZ_STEP * float(second_order_step(t - NZ_T, ZETA, WN)),
        status=lambda t: {"mode": "scas", "nz_cmd_mps2": -9.80665 + (NZ_STEP if t >= NZ_T else 0.0)},
        rates=lambda t: (0.0, 0.2 * float(second_order_step(t - NZ_T, ZETA, WN)), 0.0))
    man = _write_synthetic(
        root / "man", "case1_maneuver", 9.0, psi=PSI_TUG, cable_angle_topic=False,
        phit=lambda t: 45 * D2R * (1 - math.exp(-max(t - PHI_T0, 0.0) / PHI_TAU)),
        status=lambda t: {"mode": "scas" if t < PHI_T0 else "maneuver", "scas_pitch": "on"},
        commands=[(PHI_T0, C.autopilot_command_msg("maneuver", 45 * D2R, 30 * D2R, 4.0))],
        summary={"rejected_commands": {"bad_names": 2, "non_finite": 1}})
    roll = _write_synthetic(
        root / "roll", "roll_disturbance", 4.0, vg_offset=1 * D2R,
        phi=lambda t: ROLL_A * math.exp(-ROLL_S * max(t - ROLL_T0, 0)) * math.sin(ROLL_W * max(t - ROLL_T0, 0)),
        summary={"disturbance_start_s": ROLL_T0})
    off = _write_synthetic(
        root / "r_off", "retrieval_scas_off", 8.0, reel=_retrieval_reel,
        rates=lambda t: (0.0, 0.05 * math.exp(0.4 * t) * math.sin(9 * t), 0.1 * math.exp(0.2 * t) * math.sin(7 * t)))
    on = _write_synthetic(
        root / "r_on", "retrieval_scas_on", 8.0, reel=_retrieval_reel,
        rates=lambda t: (0.0, 0.3 * math.exp(-0.8 * t) * math.sin(9 * t), 0.1 * math.exp(-0.8 * t) * math.sin(7 * t)),
        status=lambda t: {"mode": "scas"})
    csv = root / "boundary.csv"
    csv.write_text("length_m,speed_sim_mps,speed_eig_mps,rel_diff,length_over_model_length,"
                   "status_sim,speed_exp_mps\n"          # tow-sil stability_boundary columns + one extra
                   "1.0,8.1,6.0,0.3,0.57,ok,8.3\n2.0,9.5,7.2,0.3,1.14,ok,\n"
                   "3.0,10.2,8.0,0.3,1.7,ok,10.6\n4.0,,8.8,,2.27,no_bracket,11.0\n")
    out = root / "out"
    rc = main(["report", real, str(nz), str(man), str(roll), str(off), str(on),
               "--out", str(out), "--stability", str(csv), "--quiet"])
    assert rc == 0


def _metrics(man, label):
    r = next(r for r in man["runs"] if r["label"] == label)
    return {m["key"]: m["value"] for m in r["metrics"]}, r


def test_every_figure_is_a_valid_non_blank_png(report):
    from matplotlib.image import imread
    man, out = report["manifest"], report["out"]
    assert len(man["figures"]) >= 20
    for f in man["figures"]:
        path = out / f["file"]
        with open(path, "rb") as fh:
            assert fh.read(8) == b"\x89PNG\r\n\x1a\n", f["file"]
        img = imread(str(path))
        assert img.shape[0] == f["size_px"][1] and img.shape[1] == f["size_px"][0]
        assert f["axes"], f["file"]
        for ax in f["axes"]:
            if ax["twin"]:
                continue
            x0, y0, x1, y1 = ax["bbox_px"]
            crop = img[y0 + 3:y1 - 3, x0 + 3:x1 - 3, :3]
            assert crop.size and float(crop.std()) > 0, (f["file"], ax)
            # data drawn: coloured (not grey/white/black) pixels inside the axes
            chroma = crop.max(axis=2) - crop.min(axis=2)
            assert np.count_nonzero(chroma > 0.25) >= 30, (f["file"], ax["ylabel"])


def test_paper_figures_present_with_numbers(report):
    man = report["manifest"]
    files = {f["file"]: f for f in man["figures"]}
    want = {"fig05_roll_response.png": "Fig. 5", "fig07_nz_step_pitch_nz_step.png": "Fig. 7",
            "fig09_cable_shape_case1_maneuver.png": "Fig. 9", "fig10_phi_t_case1_maneuver.png": "Fig. 10",
            "fig11_retrieval_rates.png": "Fig. 11", "fig12_cable_retrieval_retrieval_scas_off.png": "Fig. 12",
            "fig12_cable_retrieval_retrieval_scas_on.png": "Fig. 12",
            "fig13_stability_boundary.png": "Fig. 13"}
    for name, num in want.items():
        assert name in files, sorted(files)
        assert files[name]["paper_fig"] == num and files[name]["title"].startswith(num)
    # no paper figure for the plain trim run, but the always-figures for every run
    assert not any("towed_trim" in f and f.startswith("fig") for f in files)
    for r in man["runs"]:
        for suffix in ("tension_reel", "surfaces", "flight_state"):
            assert f"{r['label']}_{suffix}.png" in files
    assert "case1_maneuver_autopilot_mode.png" in files and "towed_trim_autopilot_mode.png" not in files
    # Fig. 11 overlays both retrievals, Fig. 5 has the roll run only
    assert sorted(files["fig11_retrieval_rates.png"]["runs"]) == ["retrieval_scas_off", "retrieval_scas_on"]
    assert files["fig05_roll_response.png"]["runs"] == ["roll_disturbance"]
    html = (report["out"] / "index.html").read_text()
    for f in files:
        assert f"src='{f}'" in html
    for r in man["runs"]:
        assert r["label"] in html


def test_metrics_have_the_analytic_values(report):
    man = report["manifest"]
    m, r = _metrics(man, "pitch_nz_step")
    assert r["kinds"] == ["nz_step"]
    os_, _tp, tr, ts = analytic_step_metrics(ZETA, WN)
    assert m["nz_step_time_s"] == pytest.approx(NZ_T, abs=1e-9)
    assert m["nz_overshoot_pct"] == pytest.approx(100 * os_, abs=0.1)
    assert m["nz_settling_s"] == pytest.approx(ts, abs=5e-3)
    assert m["nz_rise_s"] == pytest.approx(tr, abs=2e-3)
    assert m["nz_final_error_mps2"] == pytest.approx(0.0, abs=1e-3)

    m, r = _metrics(man, "case1_maneuver")
    assert "maneuver" in r["kinds"]
    assert m["phi_t_target_deg"] == pytest.approx(45.0)
    assert m["maneuver_start_s"] == pytest.approx(PHI_T0)
    # 45 (1 - exp(-t/tau)) stays within 5 deg of 45 after tau ln 9, Phi_T computed from the
    # cable points through ENU and a 30 deg tug heading
    assert m["phi_t_within_s"] == pytest.approx(PHI_TAU * math.log(9), abs=2e-3)
    assert m["phi_t_entry_s"] == pytest.approx(PHI_TAU * math.log(9), abs=2e-3)
    assert m["final_theta_t_deg"] == pytest.approx(30.0, abs=1e-6)
    assert m["rejected_commands"] == 3

    m, r = _metrics(man, "roll_disturbance")
    assert r["kinds"] == ["roll"]
    tpk = math.atan2(ROLL_W, ROLL_S) / ROLL_W
    peak = ROLL_A * math.exp(-ROLL_S * tpk) * math.sin(ROLL_W * tpk)
    assert m["roll_peak_deg"] == pytest.approx(peak / D2R, rel=1e-2)      # sampled at 50 Hz
    assert m["vg_final_deg"] == pytest.approx(1.0, abs=0.01)            # the sensor offset
    assert 0.5 < m["roll_settling_s"] < 4.0

    m_off, _ = _metrics(man, "retrieval_scas_off")
    m_on, _ = _metrics(man, "retrieval_scas_on")
    assert m_off["scas"] == "off" and m_on["scas"] == "on"
    assert m_off["q_growth_ratio"] > 1.2 and m_on["q_growth_ratio"] < 0.8
    assert m_off["retrieval_stop_s"] == pytest.approx(5.5, abs=0.05)


def test_real_run_metrics_agree_with_the_plant(report):
    m, r = _metrics(report["manifest"], "towed_trim")
    s = report["real_summary"]
    assert r["kinds"] == []
    # Theta_T computed here from /tow/cable/points and /tug/odom vs the plant's own cable angle
    assert m["final_theta_t_deg"] == pytest.approx(s["final_theta_t_deg"], abs=1e-6)
    assert m["peak_tension_tug_N"] == pytest.approx(s["peak_tension_tug_N"], rel=1e-9)
    assert m["alpha_min_deg"] == pytest.approx(s["alpha_range_deg"][0])
    assert m["rejected_commands"] == 0


def test_report_errors(tmp_path):
    from tow_sim.cli import main
    bad = tmp_path / "bad.csv"
    bad.write_text("length_m,speed_sim_mps\n1,2\n")
    assert main(["report", "--out", str(tmp_path / "o"), "--stability", str(bad), "--quiet"]) == 2
    assert main(["report", "--out", str(tmp_path / "o")]) == 2
    assert main(["report", str(tmp_path / "missing"), "--out", str(tmp_path / "o")]) == 2
    assert main(["report", "--out", str(tmp_path / "o"), "--stability", str(bad), "--kinds", "nope"]) == 2


def test_schedule_from_the_scenario_file(tmp_path):
    """Commands issued inside the autopilot (its mission) are not on the wire: the report takes
    them from the scenario file named in summary.json."""
    from tow_sim.analysis.run import Run, load_schedule
    from tow_sim.core.config import load_scenario
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    path = os.path.join(here, "config/scenarios/pitch_accel_step.yaml")
    cfg = load_scenario(path)
    sch = load_schedule({"scenario_file": path}, str(tmp_path / "run.mcap"))
    assert sch["source"] == "pitch_accel_step.yaml" and sch["cable_attached"] == cfg.cable.attached
    assert [(m["t_s"], m["nz_cmd_mps2"]) for m in sch["mission"]] == \
        [(m.t_s, m.nz_cmd_mps2) for m in cfg.autopilot.mission]
    run = Run(bag=str(tmp_path / "run.mcap"), schedule=sch)
    cmd = run.nz_command()
    vals = [m.nz_cmd_mps2 for m in cfg.autopilot.mission]
    first_change = next(m.t_s for m, v0 in zip(cfg.autopilot.mission[1:], vals) if m.nz_cmd_mps2 != v0)
    k = int(np.argmax(np.abs(np.diff(cmd.value)) > 0)) + 1
    assert cmd.t[k] == first_change and cmd.value[-1] == vals[-1]
    assert load_schedule({"scenario_file": "no/such/file.yaml"}, str(tmp_path / "run.mcap")) == {}
    assert load_schedule(None, str(tmp_path / "run.mcap")) == {}

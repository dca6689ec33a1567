"""The metrics table of one run: :func:`run_metrics` -> list of :class:`Metric` (pure).

Values are SI internally; angles are reported in degrees (``unit='deg'``) because that is how
the table is read.  A metric that does not apply to a run is simply absent; one that applies but
cannot be computed (never settled, no data) is nan and prints as "never" / "-".
See docs/report.md for every definition.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import metrics as M
from .run import Run, scas_state

__all__ = ["Metric", "run_metrics", "METRIC_KEYS", "PAPER_REF", "PHI_T_BAND_RAD", "DEFAULT_PHI_T_TARGET_RAD",
           "roll_event_time", "nz_step_time", "retrieval_window"]

PHI_T_BAND_RAD = math.radians(5.0)          # Sec. IV Case 1: within +-5 deg
DEFAULT_PHI_T_TARGET_RAD = math.radians(45.0)
R2D = 180.0 / math.pi

#: what the paper states for a metric (shown next to the measured values; Sec. III/IV, NOTES.md)
PAPER_REF = {
    "phi_t_target_deg": "45 (Case 1)",
    "phi_t_within_s": "~12 (Case 1)",
    "reel_initial_m": "50 (Case 2)",
    "reel_final_m": "0.6 (Case 2)",
    "retrieval_stop_s": "8 after start (Case 2)",
    "q_growth_ratio": "> 1 SCAS off, < 1 SCAS on (Fig. 11)",
}


#: every numeric metric key run_metrics can emit (what a campaign's ``metrics:`` may name;
#: tests/test_campaign.py checks that run_metrics emits no numeric key outside this list)
METRIC_KEYS = (
    "duration_s", "rejected_commands", "missed_deadlines",
    "peak_tension_tug_N", "final_tension_tug_N", "peak_tension_vehicle_N",
    "alpha_min_deg", "alpha_max_deg", "beta_min_deg", "beta_max_deg",
    "max_cmd_aileron_deg", "max_cmd_elevator_deg", "max_cmd_rudder_deg",
    "final_phi_t_deg", "final_theta_t_deg",
    "phi_t_target_deg", "maneuver_start_s", "phi_t_within_s", "phi_t_entry_s", "phi_t_overshoot_deg",
    "phi_t_final_error_deg",
    "roll_peak_deg", "roll_settling_s", "roll_final_error_deg", "vg_final_deg",
    "nz_step_time_s", "nz_step_mps2", "nz_overshoot_pct", "nz_rise_s", "nz_settling_s", "nz_cmd_mps2",
    "nz_final_error_mps2",
    "reel_initial_m", "reel_final_m", "retrieval_start_s", "retrieval_stop_s",
    "q_peak_after_stop_degps", "r_peak_after_stop_degps", "q_growth_ratio", "r_growth_ratio",
)


@dataclass
class Metric:
    key: str
    label: str
    value: object          # float, int or str
    unit: str = ""
    note: str = ""         # how it was obtained (tooltip in the HTML)

    def text(self) -> str:
        v = self.value
        if isinstance(v, bool):
            return "yes" if v else "no"
        if isinstance(v, (int, np.integer)):
            return f"{int(v)}"
        if isinstance(v, (float, np.floating)):
            if math.isnan(v):
                return "never" if self.key.endswith(("settling_s", "within_s", "entry_s")) else "-"
            a = abs(v)
            if a >= 1e4:
                s = f"{v:.0f}"
            elif 0 < a < 1e-2:
                s = f"{v:.3g}"
            else:
                s = f"{v:.3f}".rstrip("0").rstrip(".")
            if s in ("-0", ""):
                s = "0"
            return s
        return str(v)


def roll_event_time(run: Run) -> float:
    """When the roll excitation starts: summary 'disturbance_start_s' / 'event_t_s', else the
    scenario file's disturbance start, else the first roll command change (status
    'phi_cmd_rad' or the scenario mission), else the record start."""
    s = run.summary or {}
    for k in ("disturbance_start_s", "event_t_s", "roll_event_s"):
        v = s.get(k)
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            return float(v)
    v = run.schedule.get("disturbance_start_s")
    if isinstance(v, float):
        return v
    cmd = run.phi_command()
    if cmd is not None and len(cmd) > 1:
        ch = np.nonzero(np.abs(np.diff(cmd.value)) > 0)[0]
        if ch.size:
            return float(cmd.t[ch[0] + 1])
    return float(run.target.t[0]) if run.target is not None else 0.0


def nz_step_time(run: Run) -> tuple[float, float | None, float | None, str]:
    """(t_step, command before, command after, source) of the first nz command change; without a
    command: the time the measured f_z first leaves its initial value by 10 % of its total change."""
    cmd = run.nz_command()
    if cmd is not None and len(cmd) > 1:
        ch = np.nonzero(np.abs(np.diff(cmd.value)) > 1e-9)[0]
        if ch.size:
            k = ch[0] + 1
            return float(cmd.t[k]), float(cmd.value[k - 1]), float(cmd.value[-1]), cmd.key
    if run.imu is not None and len(run.imu) > 2:
        t, f = run.imu.t, run.imu.f[:, 2]
        f0, f1 = f[0], M.final_value(t, f)
        if abs(f1 - f0) > 0:
            k = int(np.argmax(np.abs(f - f0) > 0.1 * abs(f1 - f0)))
            return float(t[max(k - 1, 0)]), None, None, "estimated from the response"
    return math.nan, None, None, "none"


def retrieval_window(run: Run) -> tuple[float, float]:
    """(start, stop) of reeling: first/last time |reel rate| > 1e-4 of its peak."""
    if run.reel is None or not len(run.reel):
        return math.nan, math.nan
    r = run.reel.rate
    peak = float(np.max(np.abs(r))) if r.size else 0.0
    if peak <= 0:
        return math.nan, math.nan
    return M.active_interval(run.reel.t, r, 1e-4 * peak)


def _rejected(summary: dict) -> tuple[object, str]:
    rc = summary.get("rejected_commands")
    if isinstance(rc, dict):
        tot = sum(int(v) for v in rc.values() if isinstance(v, (int, float)))
        detail = ", ".join(f"{k}: {v}" for k, v in sorted(rc.items()) if v)
        return tot, detail
    if isinstance(rc, (int, float)) and not isinstance(rc, bool):
        return int(rc), ""
    return "n/a", "summary.json absent or without rejected_commands"


def run_metrics(run: Run, kinds: set) -> list[Metric]:
    out: list[Metric] = []
    s = run.summary or {}
    add = lambda *a, **k: out.append(Metric(*a, **k))  # noqa: E731

    add("scenario", "scenario", run.scenario,
        note="summary.json 'scenario', else bag custom_data, else directory name")
    add("kinds", "analyses", ", ".join(sorted(kinds)) or "-", note="see docs/report.md, classification")
    if "mode" in s or "mode" in run.custom_data:
        add("mode", "run mode", s.get("mode", run.custom_data.get("mode")))
    add("duration_s", "duration", run.duration(), "s", "span of the truth topics' stamps")
    if "ok" in s:
        add("ok", "run ok", bool(s["ok"]), note=str(s.get("error") or ""))
    rej, detail = _rejected(s)
    add("rejected_commands", "rejected surface commands", rej, note=detail or "summary.json")
    if "missed_deadlines" in s:
        add("missed_deadlines", "missed deadlines", s["missed_deadlines"], note="summary.json")
    if run.read_error:
        add("read_error", "bag read stopped", run.read_error)

    # tension
    if run.tension is not None and len(run.tension):
        v, t = M.peak_abs(run.tension.t, run.tension.mag)
        add("peak_tension_tug_N", "peak tension at tug", v, "N", f"at t = {t:.2f} s, |/tow/cable/tension|")
        add("final_tension_tug_N", "final tension at tug", M.final_value(run.tension.t, run.tension.mag),
            "N", "mean over the last 5 % of the record")
    elif "peak_tension_tug_N" in s:
        add("peak_tension_tug_N", "peak tension at tug", float(s["peak_tension_tug_N"]), "N", "summary.json")
    if run.tension_vehicle is not None and len(run.tension_vehicle):
        v, t = M.peak_abs(run.tension_vehicle.t, run.tension_vehicle.mag)
        add("peak_tension_vehicle_N", "peak tension at vehicle", v, "N", f"at t = {t:.2f} s")

    # alpha / beta
    if "alpha_range_deg" in s and "beta_range_deg" in s:
        note = "summary.json (local relative wind, every tick)"
        a, b = s["alpha_range_deg"], s["beta_range_deg"]
    else:
        ab = run.alpha_beta()
        note = "from /tow/target/odom body velocity (inertial; = air-relative without wind)"
        if ab is not None:
            a = [float(np.min(ab.alpha)) * R2D, float(np.max(ab.alpha)) * R2D]
            b = [float(np.min(ab.beta)) * R2D, float(np.max(ab.beta)) * R2D]
        else:
            a = b = None
    if a is not None:
        add("alpha_min_deg", "alpha min", float(a[0]), "deg", note)
        add("alpha_max_deg", "alpha max", float(a[1]), "deg", note)
        add("beta_min_deg", "beta min", float(b[0]), "deg", note)
        add("beta_max_deg", "beta max", float(b[1]), "deg", note)

    # control deflections
    if run.surface_cmd is not None and len(run.surface_cmd):
        for i, n in enumerate(("aileron", "elevator", "rudder")):
            v, t = M.peak_abs(run.surface_cmd.t, run.surface_cmd.defl[:, i])
            add(f"max_cmd_{n}_deg", f"max |{n} command|", abs(v) * R2D, "deg", f"at t = {t:.2f} s")

    ca = run.cable_angles() if run.schedule.get("cable_attached", True) else None
    if ca is not None and len(ca):
        src = ca["source"]
        fin = math.remainder(M.final_value(ca.t, np.unwrap(ca.phi_t)), 2 * math.pi)
        add("final_phi_t_deg", "final Phi_T", fin * R2D, "deg",
            f"{src}, mean over the last 5 % (wrapped to ±180 deg)")
        add("final_theta_t_deg", "final Theta_T", M.final_value(ca.t, ca.theta_t) * R2D, "deg", src)

    if "maneuver" in kinds and ca is not None and len(ca):
        target, tsrc = run.phi_t_target(DEFAULT_PHI_T_TARGET_RAD)
        if tsrc == "default":
            tsrc = "default 45 deg (Case 1)"
        t0 = run.maneuver_start()
        ph = np.unwrap(ca.phi_t)
        add("phi_t_target_deg", "Phi_T target", target * R2D, "deg", tsrc)
        add("maneuver_start_s", "maneuver start", t0, "s", "first maneuver command or status mode (else stationkeep)")
        add("phi_t_within_s", "Phi_T within ±5 deg (stays) after",
            M.settling_time(ca.t, ph, target, PHI_T_BAND_RAD, t0=t0), "s",
            "time from maneuver start after which |Phi_T - target| <= 5 deg to the end (paper: ~12 s)")
        add("phi_t_entry_s", "Phi_T first within ±5 deg after",
            M.first_entry_time(ca.t, ph, target, PHI_T_BAND_RAD, t0=t0), "s")
        d = ph - target
        sign = 1.0 if target >= value_at_start(ca.t, ph, t0) else -1.0
        add("phi_t_overshoot_deg", "Phi_T overshoot past target",
            max(0.0, float(np.max(sign * d[ca.t >= t0]))) * R2D if np.any(ca.t >= t0) else math.nan, "deg")
        add("phi_t_final_error_deg", "Phi_T final error",
            (M.final_value(ca.t, ph) - target) * R2D, "deg", "final Phi_T - target")

    if "roll" in kinds and run.target is not None and len(run.target):
        t, phi = run.target.t, run.target.euler[:, 0]
        t0 = roll_event_time(run)
        cmd = run.phi_command()
        phic = float(cmd.value[-1]) if cmd is not None and len(cmd) else 0.0
        fin = M.final_value(t, phi)
        v, tp = M.peak_abs(t, phi - fin, t0=t0)
        band = max(0.02 * abs(v), math.radians(0.05)) if math.isfinite(v) else math.radians(0.05)
        add("roll_peak_deg", "roll peak deviation", v * R2D, "deg",
            f"largest |phi - phi_final| after t = {t0:.2f} s (at {tp:.2f} s), /tow/target/odom")
        add("roll_settling_s", "roll settling time", M.settling_time(t, phi, fin, band, t0=t0), "s",
            f"into phi_final ± {band * R2D:.3f} deg (2 % of the peak, at least 0.05 deg)")
        add("roll_final_error_deg", "roll final error", (fin - phic) * R2D, "deg",
            f"final phi - command ({phic * R2D:.2f} deg)")
        if run.vgyro is not None and len(run.vgyro):
            add("vg_final_deg", "vertical gyro final phi", M.final_value(run.vgyro.t, run.vgyro.phi) * R2D,
                "deg", "/tow/sensors/vertical_gyro (includes the sensor offset)")

    if "nz_step" in kinds:
        if run.imu is not None and len(run.imu):
            t, fz = run.imu.t, run.imu.f[:, 2]
            src_sig = "/tow/sensors/imu f_z"
        elif run.accel is not None and "specific_force" in run.accel:
            t, fz = run.accel.t, run.accel.specific_force[:, 2]
            src_sig = "truth specific force from /tow/target/accel"
        else:
            t = fz = None
        if t is not None:
            ts, c0, c1, src = nz_step_time(run)
            add("nz_step_time_s", "nz step time", ts, "s", src)
            if math.isfinite(ts):
                sm = M.step_metrics(t, fz, ts)
                add("nz_step_mps2", "nz step (measured)", sm.step, "m/s^2", src_sig)
                add("nz_overshoot_pct", "nz overshoot", sm.overshoot * 100, "%", src_sig)
                add("nz_rise_s", "nz rise time 10-90 %", sm.rise_time, "s")
                add("nz_settling_s", "nz 2 % settling time", sm.settling_time, "s",
                    "into y_final ± 2 % of the step, from the step time")
                if c1 is not None:
                    add("nz_cmd_mps2", "nz command (final)", c1, "m/s^2", src)
                    add("nz_final_error_mps2", "nz final error", sm.y_final - c1, "m/s^2",
                        "final measured f_z - final command")

    if "retrieval" in kinds and run.target is not None and len(run.target):
        t0, t1 = retrieval_window(run)
        if run.reel is not None and len(run.reel):
            add("reel_initial_m", "cable length initial", float(run.reel.length[0]), "m")
            add("reel_final_m", "cable length final", float(run.reel.length[-1]), "m")
        add("retrieval_start_s", "retrieval start", t0, "s", "|reel rate| > 1e-4 of its peak")
        add("retrieval_stop_s", "retrieval stop", t1, "s")
        t, om = run.target.t, run.target.omega
        tend = float(t[-1])
        if math.isfinite(t1) and tend > t1:
            for i, n in ((1, "q"), (2, "r")):
                v, tp = M.peak_abs(t, om[:, i], t0=t1)
                add(f"{n}_peak_after_stop_degps", f"peak |{n}| after retrieval stop", abs(v) * R2D, "deg/s",
                    f"at t = {tp:.2f} s")
                w = min(2.0, 0.5 * (tend - t1))
                if w > 0:
                    add(f"{n}_growth_ratio", f"{n} amplitude growth after stop",
                        M.growth_ratio(t, om[:, i], t1, tend, w), "",
                        f"amplitude in the last {w:.1f} s / first {w:.1f} s after the stop (>1: growing)")
        add("scas", "SCAS", scas_state(run), note="summary, scenario name, commands or status (docs/report.md)")
    return out


def value_at_start(t, y, t0) -> float:
    return M.interp_at(t, y, t0)

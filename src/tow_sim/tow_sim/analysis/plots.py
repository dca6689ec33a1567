"""Report figures (matplotlib, Agg, object API: no pyplot state).

Every ``fig_*`` function takes :class:`~tow_sim.analysis.run.Run` objects (or a CSV table),
draws one figure and returns a :class:`Figure` holder; :func:`save` writes the PNG and returns
its manifest entry (file, title, paper figure number, pixel boxes of the axes and what was
drawn in them), which the report and the tests use.

Conventions: time in s; angles and rates in deg and deg/s (the axis says so); positions in m;
forces in N.  Cable projections are in the tug-fixed axes (core.cableangles) with the origin at the tow point P
(x_A forward, y_A right, z_A down; "down" is drawn downwards).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure as MplFigure
from matplotlib.image import imsave
from matplotlib.lines import Line2D
from matplotlib import rc_context

from . import geometry as G
from . import metrics as M
from .run import Run, scas_state
from .runmetrics import (DEFAULT_PHI_T_TARGET_RAD, PHI_T_BAND_RAD, nz_step_time, retrieval_window,
                         roll_event_time)

__all__ = ["Figure", "save", "fig_tension_reel", "fig_surfaces", "fig_mode", "fig_flight_state",
           "fig05_roll", "fig07_nz", "fig09_cable", "fig10_phi_t", "fig11_rates", "fig12_cable",
           "fig13_stability", "read_stability_csv", "DPI"]

DPI = 100
MANEUVER_WINDOW_S = 10.0        # Fig. 9 snapshots: 4 s maneuver + 2 s settling + 4 s stationkeeping
R2D = 180.0 / math.pi
G0 = 9.80665
STYLE = {
    "font.size": 9.5, "axes.titlesize": 10.5, "axes.labelsize": 9.5, "legend.fontsize": 8.5,
    "figure.titlesize": 12, "axes.grid": True, "grid.alpha": 0.35, "grid.linestyle": "-",
    "grid.linewidth": 0.6, "lines.linewidth": 1.5, "axes.spines.top": False,
    "axes.spines.right": False, "legend.framealpha": 0.85, "axes.formatter.useoffset": False,
    "axes.formatter.limits": (-4, 5),
}
C_TRUTH, C_MEAS, C_CMD, C_REF = "#1f5fa8", "#e07b00", "#222222", "#2a9d3a"
C_SCAS = {"on": "#1f5fa8", "off": "#c0392b", "?": "#7b4ea3"}
SURF = ("aileron", "elevator", "rudder")
SURF_SYM = (r"$\delta_a$", r"$\delta_e$", r"$\delta_r$")


@dataclass
class Figure:
    fig: MplFigure
    name: str                      # file stem
    title: str
    paper_fig: str | None = None   # "Fig. 10"
    runs: list = field(default_factory=list)
    caption: str = ""


def _new(name, title, nrows=1, ncols=1, size=(10.0, 6.0), paper_fig=None, runs=(), caption="",
         **kw) -> tuple[Figure, np.ndarray]:
    with rc_context(STYLE):
        fig = MplFigure(figsize=size, dpi=DPI, layout="constrained")
        FigureCanvasAgg(fig)
        axs = fig.subplots(nrows, ncols, squeeze=False, **kw)
        full = f"{paper_fig}  {title}" if paper_fig else title
        fig.suptitle(full, fontweight="bold")
    return Figure(fig, name, full, paper_fig, [r.label for r in runs], caption), axs


def _min_span(ax, span: float):
    """Keep a nearly constant signal from being blown up into noise: y span >= ``span``."""
    lo, hi = ax.get_ylim()
    if hi - lo < span:
        c = 0.5 * (lo + hi)
        ax.set_ylim(c - span / 2, c + span / 2)


def _legend(ax, **kw):
    h, lab = ax.get_legend_handles_labels()
    if h:
        ax.legend(loc=kw.pop("loc", "best"), **kw)


def _axes_info(fig: MplFigure, H: int) -> list:
    info = []
    for ax in fig.axes:
        if not ax.get_visible() or ax.get_label() == "<colorbar>":
            continue
        bb = ax.get_window_extent()
        lines = [ln for ln in ax.get_lines() if ln.get_label() != "_nolegend_" or True]
        pts = 0
        for ln in lines:
            x, y = ln.get_data()
            x = np.asarray(x, dtype=float)
            y = np.asarray(y, dtype=float)
            pts += int(np.count_nonzero(np.isfinite(x) & np.isfinite(y)))
        info.append({"bbox_px": [int(math.ceil(bb.x0)), int(math.ceil(H - bb.y1)),
                                 int(math.floor(bb.x1)), int(math.floor(H - bb.y0))],
                     "lines": len(lines), "points": pts, "collections": len(ax.collections),
                     "title": ax.get_title(), "ylabel": ax.get_ylabel(), "xlabel": ax.get_xlabel(),
                     "twin": bool(getattr(ax, "_tow_twin", False))})
    return info


def save(f: Figure, out_dir: str) -> dict:
    """Write ``out_dir/<name>.png`` and return its manifest entry."""
    path = os.path.join(out_dir, f.name + ".png")
    with rc_context(STYLE):
        f.fig.canvas.draw()              # one draw: the PNG is the canvas buffer of this draw
        W, H = f.fig.canvas.get_width_height()
        info = _axes_info(f.fig, H)
        rgba = np.asarray(f.fig.canvas.buffer_rgba())
        imsave(path, rgba, format="png", metadata={"Title": f.title, "Software": "tow-sil report"})
    return {"file": os.path.basename(path), "title": f.title, "paper_fig": f.paper_fig,
            "runs": f.runs, "caption": f.caption, "size_px": [W, H], "axes": info}


def _time_axes(axs, label="time t (s)", runs=()):
    for ax in np.ravel(axs):
        ax.set_xlabel(label)
    if runs:
        shade_faults(np.ravel(axs)[0].figure, runs)


def fault_windows(run) -> list[tuple[str, float, float]]:
    """(id, start, end) in simulation s of every fault that acted in the run (summary.json
    'faults': activated_s, ended_s; an open-ended one or one the run ended in runs to the end)."""
    s = getattr(run, "summary", None) or {}
    out = []
    rate = s.get("control_rate_hz") or 100.0
    for f in s.get("faults") or []:
        a = f.get("activated_s")
        if a is None:
            continue
        b = f.get("ended_s")
        if b is None:
            b = a + (f.get("active_ticks") or 1) / rate
        out.append((str(f.get("id")), float(a), float(b)))
    return out


def shade_faults(fig, runs) -> None:
    """Shade each fault window on every time axis of ``fig`` (not the twins) and name it at the
    top of the first axis (docs/report.md)."""
    wins = [w for r in runs for w in fault_windows(r)]
    if not wins:
        return
    axes = [ax for ax in fig.axes if not getattr(ax, "_tow_twin", False)]
    cols = ("#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22")
    for i, (fid, a, b) in enumerate(wins):
        c = cols[i % len(cols)]
        for ax in axes:
            ax.axvspan(a, b, color=c, alpha=0.12, lw=0, zorder=0)
        if axes:
            axes[0].text(a, 1.0, f" {fid}", transform=axes[0].get_xaxis_transform(), fontsize=7,
                         color=c, va="top", ha="left", clip_on=True)


def _twin(ax):
    t = ax.twinx()
    t._tow_twin = True
    t.grid(False)
    t.spines["right"].set_visible(True)
    return t


# ----------------------------------------------------------------------------- always
def fig_tension_reel(run: Run) -> Figure | None:
    have_T = run.tension is not None and len(run.tension)
    have_R = run.reel is not None and len(run.reel)
    if not (have_T or have_R):
        return None
    f, axs = _new(f"{run.label}_tension_reel", f"Cable tension and reel - {run.label}",
                  nrows=2, sharex=True, size=(10, 6.5), runs=[run],
                  caption="Tension magnitude at the tug (truth /tow/cable/tension; measured "
                          "/tow/sensors/tension if recorded) and deployed length / reel rate.")
    with rc_context(STYLE):
        ax = axs[0, 0]
        if have_T:
            ax.plot(run.tension.t, run.tension.mag, color=C_TRUTH, label="at tug, truth |/tow/cable/tension|")
        if run.sensor_tension is not None and len(run.sensor_tension):
            ax.plot(run.sensor_tension.t, run.sensor_tension.mag, color=C_MEAS, lw=1.0, alpha=0.8,
                    label="at tug, measured /tow/sensors/tension")
        if run.tension_vehicle is not None and len(run.tension_vehicle):
            ax.plot(run.tension_vehicle.t, run.tension_vehicle.mag, color=C_REF, label="at vehicle")
        trim = (run.summary or {}).get("trim") or {}
        if isinstance(trim.get("tension_vehicle_N"), (int, float)):
            ax.plot([ax.get_xlim()[0] if not have_T else run.tension.t[0]], [trim["tension_vehicle_N"]],
                    marker="o", ls="none", color=C_REF, mfc="white", ms=7,
                    label=f"at vehicle, trim ({trim['tension_vehicle_N']:.1f} N)")
        ax.set_ylabel("tension T (N)")
        ax.set_title("a) cable tension", loc="left")
        lo, hi = ax.get_ylim()
        ax.set_ylim(min(0.0, lo), hi + 0.05 * (hi - min(0.0, lo)))
        _legend(ax, loc="lower right")
        ax = axs[1, 0]
        if have_R:
            ax.plot(run.reel.t, run.reel.length, color=C_TRUTH, label="deployed length r (m)")
            ax.set_ylabel("deployed cable length (m)")
            _min_span(ax, 1.0)
            ax2 = _twin(ax)
            ax2.plot(run.reel.t, run.reel.rate, color=C_MEAS, ls="--", lw=1.2,
                     label="reel rate dr/dt (m/s, + paying out)")
            ax2.set_ylabel("reel rate (m/s, + paying out)")
            _min_span(ax2, 1.0)
            h1, l1 = ax.get_legend_handles_labels()
            h2, l2 = ax2.get_legend_handles_labels()
            ax.legend(h1 + h2, l1 + l2, loc="best")
        ax.set_title("b) reel (/tow/reel/state)", loc="left")
        _time_axes(axs[-1], runs=[run])
    return f


def fig_surfaces(run: Run) -> Figure | None:
    have_c = run.surface_cmd is not None and len(run.surface_cmd)
    have_a = run.surfaces is not None and len(run.surfaces)
    if not (have_c or have_a):
        return None
    f, axs = _new(f"{run.label}_surfaces", f"Control deflections, commanded and actual - {run.label}",
                  nrows=3, sharex=True, size=(10, 7), runs=[run],
                  caption="Commanded (/tow/autopilot/surface_cmd) and actual (/tow/target/surfaces) "
                          "deflections, core sign convention.")
    with rc_context(STYLE):
        for i, (n, sym) in enumerate(zip(SURF, SURF_SYM)):
            ax = axs[i, 0]
            if have_a:
                ax.plot(run.surfaces.t, run.surfaces.defl[:, i] * R2D, color=C_TRUTH,
                        label="actual (/tow/target/surfaces)")
            if have_c:
                ax.plot(run.surface_cmd.t, run.surface_cmd.defl[:, i] * R2D, color=C_MEAS, ls="--",
                        lw=1.2, label="commanded (/tow/autopilot/surface_cmd)")
            ax.set_ylabel(f"{n} {sym} (deg)")
            _min_span(ax, 0.5)
            if i == 0:
                _legend(ax, loc="upper right")
        _time_axes(axs[-1], runs=[run])
    return f


STATUS_LEVELS = ("ma_progress", "phase_in_factor")                 # numeric, 0..1
STATUS_FLAGS = ("scas_roll", "scas_pitch", "scas_yaw", "saturated_roll", "saturated_pitch",
                "saturated_yaw")                                     # on/off or 0/1


def _flag(v) -> float:
    if v is None:
        return math.nan
    t = str(v).strip().lower()
    if t in ("on", "true", "yes"):
        return 1.0
    if t in ("off", "false", "no"):
        return 0.0
    try:
        return 1.0 if float(t) != 0 else 0.0
    except ValueError:
        return math.nan


def fig_mode(run: Run) -> Figure | None:
    if run.status is None or not len(run.status):
        return None
    modes = list(dict.fromkeys(["off", "scas", "maneuver", "stationkeep"]))
    for m in run.status.mode:
        if m not in modes:
            modes.append(m)
    used = [m for m in modes if m in set(run.status.mode)]
    idx = {m: i for i, m in enumerate(used)}
    vals = run.status["values"]
    levels = {k: np.array([_to_num(v.get(k)) for v in vals]) for k in STATUS_LEVELS}
    levels = {k: a for k, a in levels.items() if np.any(np.isfinite(a))}
    flags = {k: np.array([_flag(v.get(k)) for v in vals]) for k in STATUS_FLAGS}
    flags = {k: a for k, a in flags.items() if np.any(np.isfinite(a))}
    rows = 1 + bool(levels) + bool(flags)
    f, axs = _new(f"{run.label}_autopilot_mode", f"Autopilot mode - {run.label}",
                  nrows=rows, sharex=True, size=(10, 3.6 + 2.6 * (rows - 1)), runs=[run],
                  caption="'mode' value of /tow/autopilot/status; red marks: level WARN or ERROR; "
                          "dotted lines: operator commands (/tow/autopilot/command)."
                          + (" Below: maneuver progress and phase-in factor, and the per-axis SCAS "
                             "and saturation flags (bar = on), from the same status values."
                             if rows > 1 else ""))
    with rc_context(STYLE):
        ax = axs[0, 0]
        t = run.status.t
        y = np.array([idx[m] for m in run.status.mode], float)
        ax.step(t, y, where="post", color=C_TRUTH, lw=2, label="mode")
        bad = np.array([lv not in ("OK", 0, b"\x00") for lv in run.status.level])
        if np.any(bad):
            ax.plot(t[bad], y[bad], "o", color=C_SCAS["off"], ms=4, label="status level WARN/ERROR")
        for tc, c in run.commands:
            ax.axvline(tc, color=C_CMD, ls=":", lw=1)
            txt = c.get("mode", "invalid") if isinstance(c, dict) else "?"
            if isinstance(c, dict) and "error" in c:
                txt = "rejected"
            ax.annotate(f"cmd: {txt}", (tc, 0.97), xycoords=("data", "axes fraction"), rotation=90,
                        va="top", ha="right", fontsize=8,
                        bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="none", alpha=0.85))
        ax.set_yticks(range(len(used)), used)
        ax.set_ylim(-0.5, len(used) - 0.5)
        ax.set_ylabel("autopilot mode")
        ax.set_title("a) mode (/tow/autopilot/status)", loc="left")
        _legend(ax, loc="lower right")
        r = 1
        if levels:
            b = axs[r, 0]
            r += 1
            for k, a in levels.items():
                b.plot(t, a, lw=1.8, label=k)
            b.set_ylim(-0.05, 1.05)
            b.set_ylabel("fraction (-)")
            b.set_title("b) maneuver progress and phase-in", loc="left")
            _legend(b, loc="center right")
        if flags:
            c = axs[r, 0]
            names = list(flags)
            for j, k in enumerate(names):
                on = flags[k] > 0.5
                col = C_SCAS["off"] if k.startswith("saturated") else C_REF
                c.fill_between(t, j - 0.35, j + 0.35, where=on, step="post", color=col, alpha=0.75, lw=0)
                c.plot(t, np.where(on, np.nan, j + 0.0), color="0.6", lw=1.0)   # off: grey line
            c.set_yticks(range(len(names)), names)
            c.set_ylim(-0.6, len(names) - 0.4)
            c.set_title(f"{'bc'[r - 1]}) flags (bar = on, grey line = off)", loc="left")
            c.grid(axis="y", visible=False)
        _time_axes(axs[-1], runs=[run])
    return f


def _to_num(v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def fig_flight_state(run: Run) -> Figure | None:
    if run.target is None or not len(run.target):
        return None
    f, axs = _new(f"{run.label}_flight_state", f"Towed vehicle attitude, rates, alpha and beta - {run.label}",
                  nrows=3, sharex=True, size=(10, 7.5), runs=[run],
                  caption="Truth from /tow/target/odom: 3-2-1 Euler angles, body rates (FRD), and "
                          "alpha/beta from the body-axis inertial velocity (air-relative when there "
                          "is no wind or wake).")
    t = run.target.t
    e = run.target.euler
    with rc_context(STYLE):
        ax = axs[0, 0]
        ax.plot(t, e[:, 0] * R2D, label=r"roll $\Phi$")
        ax.plot(t, e[:, 1] * R2D, label=r"pitch $\Theta$")
        ax.plot(t, np.unwrap(e[:, 2]) * R2D, label=r"heading $\Psi$")
        ax.set_ylabel("Euler angles (deg)")
        _min_span(ax, 1.0)
        _legend(ax, loc="upper right", ncols=3)
        ax = axs[1, 0]
        for i, n in enumerate("pqr"):
            ax.plot(t, run.target.omega[:, i] * R2D, label=f"${n}$")
        ax.set_ylabel("body rates (deg/s)")
        _min_span(ax, 1.0)
        _legend(ax, loc="upper right", ncols=3)
        ax = axs[2, 0]
        ab = run.alpha_beta()
        ax.plot(ab.t, ab.alpha * R2D, label=r"$\alpha$")
        ax.plot(ab.t, ab.beta * R2D, label=r"$\beta$")
        ax.set_ylabel("alpha, beta (deg)")
        _min_span(ax, 1.0)
        _legend(ax, loc="upper right", ncols=2)
        _time_axes(axs[-1], runs=[run])
    return f


# ----------------------------------------------------------------------------- paper figures
def fig05_roll(runs: list[Run]) -> Figure | None:
    runs = [r for r in runs if r.target is not None and len(r.target)]
    if not runs:
        return None
    f, axs = _new("fig05_roll_response", "Roll responses", nrows=len(runs), sharex=False,
                  size=(10, 2.2 + 2.6 * len(runs)), paper_fig="Fig. 5", runs=runs,
                  caption="Roll angle: truth from the /tow/target/odom attitude and the measurement "
                          "of /tow/sensors/vertical_gyro (which includes its offset). Paper: a) 1 N m "
                          "external disturbance, b) 1 deg sensor offset.")
    with rc_context(STYLE):
        for k, run in enumerate(runs):
            ax = axs[k, 0]
            ax.plot(run.target.t, run.target.euler[:, 0] * R2D, color=C_TRUTH,
                    label=r"$\Phi$ truth (/tow/target/odom)")
            if run.vgyro is not None and len(run.vgyro):
                ax.plot(run.vgyro.t, run.vgyro.phi * R2D, color=C_MEAS, ls="--", lw=1.2,
                        label=r"$\Phi$ measured (/tow/sensors/vertical_gyro)")
            cmd = run.phi_command()
            if cmd is not None and len(cmd):
                ax.step(cmd.t, cmd.value * R2D, where="post", color=C_CMD, ls=":", label=r"$\Phi_c$ command")
            t0 = roll_event_time(run)
            if t0 > run.target.t[0]:
                ax.axvline(t0, color="0.4", ls=":", lw=1)
                ax.annotate("event", (t0, 1), xycoords=("data", "axes fraction"), ha="left", va="top",
                            fontsize=8, xytext=(3, -3), textcoords="offset points")
            ax.set_title(f"{'abcdefghij'[k % 10]}) {run.label}", loc="left")
            ax.set_ylabel("roll angle (deg)")
            _min_span(ax, 0.2)
            _legend(ax, loc="best")
            ax.set_xlabel("time t (s)")
    return f


def fig07_nz(run: Run) -> Figure | None:
    sig = None
    if run.imu is not None and len(run.imu):
        sig = (run.imu.t, run.imu.f[:, 2], "accelerometer f_z (/tow/sensors/imu)")
    truth = None
    if run.accel is not None and "specific_force" in run.accel:
        truth = (run.accel.t, run.accel.specific_force[:, 2], "truth f_z (from /tow/target/accel)")
    if sig is None and truth is None:
        return None
    sig = sig or truth
    f, axs = _new(f"fig07_nz_step_{run.label}", f"Normal (z-axis) acceleration response to step command - {run.label}",
                  nrows=3, sharex=True, size=(10, 8), paper_fig="Fig. 7", runs=[run],
                  caption="Body-z specific force (FRD, + down; level flight at trim reads about -g), "
                          "the command from /tow/autopilot/status when reported, pitch rate and "
                          "elevator. Band: final value ± 2 % of the step.")
    ts, _c0, _c1, src = nz_step_time(run)
    with rc_context(STYLE):
        ax = axs[0, 0]
        ax.plot(sig[0], sig[1], color=C_TRUTH, label=sig[2])
        if truth is not None and truth is not sig:
            ax.plot(truth[0], truth[1], color="0.55", lw=1.0, label=truth[2])
        cmd = run.nz_command()
        if cmd is not None and len(cmd):
            src = "scenario mission" if "mission" in cmd.key else f"{cmd.key}, /tow/autopilot/status"
            ax.step(cmd.t, cmd.value, where="post", color=C_CMD, ls="--", lw=1.3,
                    label=f"command ({src})")
        if math.isfinite(ts):
            sm = M.step_metrics(sig[0], sig[1], ts)
            if math.isfinite(sm.step) and sm.step != 0:
                b = 0.02 * abs(sm.step)
                ax.axhspan(sm.y_final - b, sm.y_final + b, color=C_REF, alpha=0.15, lw=0,
                           label="final value ± 2 % of step")
                ax.set_title(f"a) step {sm.step:+.2f} m/s$^2$ at t = {ts:.2f} s: overshoot "
                             f"{sm.overshoot * 100:.1f} %, rise 10-90 % {sm.rise_time:.3f} s, "
                             f"2 % settling {sm.settling_time:.3f} s", loc="left")
        ax.set_ylabel(r"$f_z$ (m/s$^2$, FRD + down)")
        _min_span(ax, 0.5)
        sec = ax.secondary_yaxis("right", functions=(lambda x: x / G0, lambda x: x * G0))
        sec.set_ylabel("(g)")
        _legend(ax, loc="upper right")
        ax = axs[1, 0]
        gy = (run.imu.t, run.imu.gyro[:, 1], "rate gyro q (/tow/sensors/imu)") if run.imu is not None else None
        if run.target is not None and len(run.target):
            ax.plot(run.target.t, run.target.omega[:, 1] * R2D, color=C_TRUTH, label="q truth (/tow/target/odom)")
        if gy is not None:
            ax.plot(gy[0], gy[1] * R2D, color=C_MEAS, ls="--", lw=1.0, label=gy[2])
        ax.set_ylabel("pitch rate q (deg/s)")
        ax.set_title("b) pitch rate", loc="left")
        _min_span(ax, 1.0)
        _legend(ax, loc="upper right")
        ax = axs[2, 0]
        ax.set_title("c) elevator", loc="left")
        if run.surfaces is not None and len(run.surfaces):
            ax.plot(run.surfaces.t, run.surfaces.defl[:, 1] * R2D, color=C_TRUTH, label="actual")
        if run.surface_cmd is not None and len(run.surface_cmd):
            ax.plot(run.surface_cmd.t, run.surface_cmd.defl[:, 1] * R2D, color=C_MEAS, ls="--", lw=1.2,
                    label="commanded")
        ax.set_ylabel(r"elevator $\delta_e$ (deg)")
        _min_span(ax, 0.5)
        _legend(ax, loc="upper right")
        _time_axes(axs[-1], runs=[run])
    return f


def _snapshot_indices(t: np.ndarray, n: int, t0: float | None = None, t1: float | None = None,
                      extra: tuple = ()) -> list:
    """Indices of the samples nearest to n times evenly spaced over [t0, t1] and to ``extra``."""
    if t is None or not len(t):
        return []
    t0 = float(t[0]) if t0 is None else max(float(t[0]), float(t0))
    t1 = float(t[-1]) if t1 is None else min(float(t[-1]), float(t1))
    want = np.concatenate([np.linspace(t0, t1, max(1, n)), np.asarray(extra, float)])
    idx = sorted({int(np.argmin(np.abs(t - w))) for w in want})
    return idx


def _cable_projection(run: Run, axes_pairs, names, n_snap, t0=None, t1=None, extra=()):
    """Draw cable snapshots on several axes; ``axes_pairs``: [(ax, i_h, i_v), ...] component indices."""
    idx = _snapshot_indices(run.cable_t, n_snap, t0, t1, extra)
    qt = run.cable_tug_quat()
    from matplotlib import colormaps
    cmap = colormaps["viridis"]
    tt = run.cable_t
    span = max(float(tt[idx[-1]] - tt[idx[0]]), 1e-9) if idx else 1.0
    t_break = run.cable_break_t()
    for j, k in enumerate(idx):
        xyz = G.cable_in_tug_axes(run.cable_points[k], qt[k])
        col = cmap(0.92 * (tt[k] - tt[idx[0]]) / span)
        broken = t_break is not None and tt[k] >= t_break - 1e-9
        if broken:            # after the break: the free chain as it is, no line from P to its free end
            xyz = xyz[1:]
        for ax, ih, iv in axes_pairs:
            ax.plot(xyz[:, ih], xyz[:, iv], "-", color=col, lw=1.4, marker=".", ms=3,
                    label=f"t = {tt[k]:.1f} s" + (" (broken: free chain)" if broken else ""))
            ax.plot(xyz[-1, ih], xyz[-1, iv], marker="v", color=col, ms=8, ls="none", mec="k", mew=0.5)
    for ax, ih, iv in axes_pairs:
        ax.plot([0], [0], marker="*", color="k", ms=11, ls="none")
        ax.set_xlabel(names[ih])
        ax.set_ylabel(names[iv])
        ax.set_aspect("equal", adjustable="datalim")
    return idx


_AX_NAMES = (r"$x_A$ (m, forward)", r"$y_A$ (m, right)", r"$z_A$ (m, down)")


def _cable_legend(fig, ax, **kw):
    h, lab = ax.get_legend_handles_labels()
    extra = [Line2D([], [], marker="*", color="k", ls="none", ms=10, label="tow point P"),
             Line2D([], [], marker="v", color="0.5", mec="k", ls="none", ms=8, label="vehicle")]
    kw.setdefault("loc", "best")
    ax.legend(h + extra, lab + [e.get_label() for e in extra], fontsize=8, **kw)


def fig09_cable(run: Run, n_snap: int = 6) -> Figure | None:
    if run.cable_t is None or not len(run.cable_t):
        return None
    f, axs = _new(f"fig09_cable_shape_{run.label}", f"Tow cable shape during maneuver - {run.label}",
                  nrows=1, ncols=2, size=(12, 6), paper_fig="Fig. 9", runs=[run],
                  caption="Cable points (/tow/cable/points) at several times (evenly over the 10 s "
                          "from the maneuver start, plus the first and last samples), relative to the "
                          "tow point P, in tug-fixed axes (/tug/odom attitude at the same stamp). a) x_A-y_A "
                          "plane, seen from above, flight direction up; b) y_A-z_A plane, seen from "
                          "behind the tug.")
    with rc_context(STYLE):
        a, b = axs[0, 0], axs[0, 1]
        # Sec. IV Case 1 shows the 4 s maneuver, 2 s settling and 4 s stationkeeping: snapshots
        # over the 10 s from the maneuver start, plus the first and last samples
        tt = run.cable_t
        ts = run.maneuver_start()
        _cable_projection(run, [(a, 1, 0), (b, 1, 2)], _AX_NAMES, n_snap, t0=ts,
                          t1=min(float(tt[-1]), ts + MANEUVER_WINDOW_S), extra=(tt[0], tt[-1]))
        a.set_title(r"a) $x_A y_A$-plane projection (from above)", loc="left")
        b.set_title(r"b) $y_A z_A$-plane projection (from behind)", loc="left")
        b.invert_yaxis()
        _cable_legend(f.fig, b)
    return f


def _vehicle_path(run: Run, t_from: float) -> np.ndarray:
    """Vehicle c.g. relative to P in tug-fixed axes for t >= t_from: /tow/target/odom positions
    (full rate) minus P interpolated between the cable snapshots; the cable snapshots' last
    points if there is no odometry."""
    tt = run.cable_t
    if run.target is not None and len(run.target) and len(tt) > 1:
        sel = run.target.t >= t_from
        t = run.target.t[sel]
        Pc = np.array([p[0] for p in run.cable_points])
        Pi = np.stack([np.interp(t, tt, Pc[:, i]) for i in range(3)], axis=1)
        return G.to_tug_axes(run.target.pos[sel] - Pi, run.tug_quat_at(t))
    qt = run.cable_tug_quat()
    sel = np.nonzero(tt >= t_from)[0]
    return np.array([G.cable_in_tug_axes(run.cable_points[k], qt[k])[-1] for k in sel]).reshape(-1, 3)


def fig12_cable(run: Run, n_snap: int = 8) -> Figure | None:
    if run.cable_t is None or not len(run.cable_t):
        return None
    t0, t1 = retrieval_window(run)
    tt = run.cable_t
    after = math.isfinite(t1) and tt[-1] > t1 + 0.5
    f, axs = _new(f"fig12_cable_retrieval_{run.label}", f"Tow cable shape during retrieval - {run.label}",
                  nrows=1, ncols=2 if after else 1, size=(14, 5.8) if after else (11, 5.5),
                  paper_fig="Fig. 12", runs=[run],
                  width_ratios=[2.2, 1] if after else None,
                  caption="Cable points (/tow/cable/points) at several times, x_A-z_A projection (side "
                          "view, flight direction to the right, down drawn downwards), origin at the "
                          "tow point P, tug-fixed axes. a) while reeling in; b) after the reel "
                          "stopped (zoom on P, with the vehicle's path).")
    with rc_context(STYLE):
        ax = axs[0, 0]
        ta = float(tt[0]) if not math.isfinite(t0) else t0
        tb = float(tt[-1]) if not math.isfinite(t1) else t1
        _cable_projection(run, [(ax, 0, 2)], _AX_NAMES, n_snap, t0=ta, t1=tb)
        ax.invert_yaxis()
        ax.set_title(r"a) $x_A z_A$ projection while reeling in" if math.isfinite(t0)
                     else r"$x_A z_A$ projection", loc="left")
        _cable_legend(f.fig, ax)
        if after:
            b = axs[0, 1]
            path = _vehicle_path(run, t1)
            b.plot(path[:, 0], path[:, 2], color="0.6", lw=0.8, label="vehicle path")
            _cable_projection(run, [(b, 0, 2)], _AX_NAMES, min(n_snap, 6), t0=t1, t1=float(tt[-1]))
            b.invert_yaxis()
            b.set_title(f"b) after the reel stopped (t > {t1:.1f} s)", loc="left")
            _cable_legend(f.fig, b, loc="center left", bbox_to_anchor=(1.0, 0.5))
    return f


def fig10_phi_t(run: Run) -> Figure | None:
    ca = run.cable_angles()
    if ca is None or not len(ca):
        return None
    target, tsrc = run.phi_t_target(DEFAULT_PHI_T_TARGET_RAD)
    if tsrc == "default":
        tsrc = "Case 1 default"
    t0 = run.maneuver_start()
    f, axs = _new(f"fig10_phi_t_{run.label}", f"Tow cable angle $\\Phi_T$ during maneuver - {run.label}",
                  nrows=2, sharex=True, size=(10, 6.5), paper_fig="Fig. 10", runs=[run],
                  caption=f"Cable azimuth Phi_T at the vehicle ({ca['source']}); target "
                          f"{target * R2D:.1f} deg ({tsrc}) with the ±5 deg band of Sec. IV Case 1. "
                          "Lower panel: cable elevation Theta_T.")
    ph = np.unwrap(ca.phi_t)
    with rc_context(STYLE):
        ax = axs[0, 0]
        ax.axhspan((target - PHI_T_BAND_RAD) * R2D, (target + PHI_T_BAND_RAD) * R2D, color=C_REF,
                   alpha=0.15, lw=0, label="target ±5 deg")
        ax.axhline(target * R2D, color=C_REF, ls="--", lw=1.2, label=f"target {target * R2D:.1f} deg ({tsrc})")
        ax.plot(ca.t, ph * R2D, color=C_TRUTH, label=rf"$\Phi_T$ ({ca['source']})")
        if ca["source"] != "/tow/cable/points" and run.cable_t is not None and len(run.cable_t):
            cp = run.cable_angles_from_points()
            ax.plot(cp.t, np.unwrap(cp.phi_t) * R2D, color="0.45", lw=1.0, ls="--",
                    label=r"$\Phi_T$ truth (from /tow/cable/points)")
        tin = M.settling_time(ca.t, ph, target, PHI_T_BAND_RAD, t0=t0)
        if math.isfinite(tin):
            ax.axvline(t0 + tin, color=C_CMD, ls=":", lw=1.2)
            ax.annotate(f"within ±5 deg from t = {t0 + tin:.2f} s\n({tin:.2f} s after the start)",
                        ((t0 + tin), (target - PHI_T_BAND_RAD) * R2D), xytext=(6, -30),
                        textcoords="offset points", fontsize=8.5,
                        bbox=dict(boxstyle="round", fc="white", ec="0.7", alpha=0.9))
        else:
            ax.text(0.99, 0.03, "never settles within ±5 deg", transform=ax.transAxes, ha="right",
                    fontsize=8.5, color=C_SCAS["off"])
        if t0 > ca.t[0]:
            ax.axvline(t0, color="0.4", ls=":", lw=1)
            ax.annotate("maneuver start", (t0, 0.97), xycoords=("data", "axes fraction"), rotation=90,
                        va="top", ha="right", fontsize=8, color="0.3")
        ax.set_ylabel(r"$\Phi_T$ (deg)")
        ax.set_title(r"a) cable azimuth $\Phi_T$ (+ clockwise seen from behind)", loc="left")
        _legend(ax, loc="best")
        ax = axs[1, 0]
        ax.plot(ca.t, ca.theta_t * R2D, color=C_MEAS, label=rf"$\Theta_T$ ({ca['source']})")
        ax.set_ylabel(r"$\Theta_T$ (deg)")
        ax.set_title(r"b) cable elevation $\Theta_T$ (from the trailing direction)", loc="left")
        _legend(ax, loc="best")
        _min_span(ax, 1.0)
        _time_axes(axs[-1], runs=[run])
    return f


def fig11_rates(runs: list[Run]) -> Figure | None:
    runs = [r for r in runs if r.target is not None and len(r.target)]
    if not runs:
        return None
    f, axs = _new("fig11_retrieval_rates", "Towed vehicle angular rates during retrieval", nrows=3,
                  sharex=True, size=(10, 8), paper_fig="Fig. 11", runs=runs,
                  caption="Body pitch and yaw rates (truth, /tow/target/odom) with the SCAS off and on; "
                          "grey: reeling in (/tow/reel/state rate non-zero). Paper: with the SCAS off "
                          "the pitch rate grows after retrieval stops at 8 s.")
    with rc_context(STYLE):
        seen = {}
        for run in runs:
            st = scas_state(run)
            n = seen.get(st, 0)
            seen[st] = n + 1
            ls = ("-", "--", "-.", ":")[n % 4]
            lab = f"SCAS {st} - {run.label}" if st != "?" else run.label
            col = C_SCAS[st]
            axs[0, 0].plot(run.target.t, run.target.omega[:, 1] * R2D, color=col, ls=ls, label=lab)
            axs[1, 0].plot(run.target.t, run.target.omega[:, 2] * R2D, color=col, ls=ls, label=lab)
            if run.reel is not None and len(run.reel):
                axs[2, 0].plot(run.reel.t, run.reel.length, color=col, ls=ls, label=lab)
        t0, t1 = retrieval_window(runs[0])
        for ax in axs[:, 0]:
            if math.isfinite(t0):
                ax.axvspan(t0, t1, color="0.85", alpha=0.5, lw=0)
                ax.axvline(t1, color="0.4", ls=":", lw=1)
        axs[0, 0].set_ylabel("pitch rate q (deg/s)")
        axs[0, 0].set_title("a) pitch rate", loc="left")
        axs[1, 0].set_ylabel("yaw rate r (deg/s)")
        axs[1, 0].set_title("b) yaw rate", loc="left")
        axs[2, 0].set_ylabel("deployed length (m)")
        for ax in axs[:, 0]:
            _min_span(ax, 1.0)
        _legend(axs[0, 0], loc="upper left")
        _time_axes(axs[-1], runs=runs)
    return f


# ----------------------------------------------------------------------------- Fig. 13
_REQ = ("length_m", "speed_sim_mps", "speed_eig_mps")


def read_stability_csv(path: str) -> dict:
    """Columns of the stability-boundary CSV as float arrays (blank / non-numeric = nan).
    Required: length_m, speed_sim_mps, speed_eig_mps; other columns are kept."""
    import csv
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    rows = [r for r in rows if r and not r[0].lstrip().startswith("#")]
    if not rows:
        raise ValueError(f"{path}: empty CSV")
    head = [h.strip() for h in rows[0]]
    miss = [c for c in _REQ if c not in head]
    if miss:
        raise ValueError(f"{path}: missing column(s) {miss} (have {head})")
    cols = {h: [] for h in head}
    for r in rows[1:]:
        for h, v in zip(head, r + [""] * (len(head) - len(r))):
            try:
                cols[h].append(float(v))
            except ValueError:
                cols[h].append(math.nan)
    return {h: np.array(v, dtype=float) for h, v in cols.items()}


def fig13_stability(table: dict, source: str = "") -> Figure:
    """Wind speed on x, tether length on y (as ``tow-sil stability_boundary`` draws it): the
    linear-theory boundary as a line, the simulation's points as circles, other ``speed_*``
    columns as further series; the region beyond the eigenvalue boundary is shaded unstable."""
    f, axs = _new("fig13_stability_boundary", "Lateral motion stability boundaries", size=(9, 6.2),
                  paper_fig="Fig. 13",
                  caption="Per tether length, the wind speed at which the lateral oscillation neither "
                          "grows nor decays: nonlinear simulation (speed_sim_mps, circles) and the "
                          "eigenvalues of the linearised plant (speed_eig_mps, line); other speed_* "
                          "columns as given. Shaded: beyond the eigenvalue boundary (laterally "
                          f"unstable). {source}")
    L = table["length_m"]
    order = np.argsort(L)
    L = L[order]
    extra = [k for k in table if k.startswith("speed_") and k not in _REQ]
    others = ["#2a9d3a", "#7b4ea3", "#8c564b", "#e377c2"]
    with rc_context(STYLE):
        ax = axs[0, 0]
        ve, vs = table["speed_eig_mps"][order], table["speed_sim_mps"][order]
        oke, oks = np.isfinite(ve) & np.isfinite(L), np.isfinite(vs) & np.isfinite(L)
        allv = np.concatenate([v[np.isfinite(v)] for v in [ve, vs] + [table[k] for k in extra]] or [np.zeros(0)])
        vmax = float(np.max(allv)) * 1.15 if allv.size else 1.0
        if oke.sum() >= 2:
            ax.fill_betweenx(L[oke], ve[oke], vmax, color=C_SCAS["off"], alpha=0.10, lw=0,
                             label="laterally unstable (beyond the linear boundary)")
        if np.any(oke):
            ax.plot(ve[oke], L[oke], "-", color=C_CMD, lw=1.6, marker="s", ms=4,
                    label="linear theory: eigenvalues (speed_eig_mps)")
        if np.any(oks):
            ax.plot(vs[oks], L[oks], "o", mfc="none", mec=C_TRUTH, ms=8, mew=1.6,
                    label="nonlinear simulation: sustained oscillation (speed_sim_mps)")
        for i, k in enumerate(extra):
            v = table[k][order]
            ok = np.isfinite(v) & np.isfinite(L)
            if np.any(ok):
                ax.plot(v[ok], L[ok], "^:", color=others[i % 4], ms=6, label=k)
        ax.set_xlim(left=0.0, right=vmax)
        ax.set_ylim(bottom=0.0)
        ax.set_xlabel("wind speed V (m/s)")
        ax.set_ylabel("tether length L (m)")
        if "length_over_model_length" in table:
            r = table["length_over_model_length"][order]
            ok = np.isfinite(r) & (L > 0)
            if np.any(ok):
                ml = float(np.median(L[ok] / r[ok]))
                sec = ax.secondary_yaxis("right", functions=(lambda y: y / ml, lambda y: y * ml))
                sec.set_ylabel("L / model length")
        _legend(ax, loc="upper left")
    return f

"""Lateral stability boundary of a body towed from a point away from its c.g. (Sec. V, Fig. 13).

Pure core (no rclpy, no I/O).  A "case" is one (tether length L, wind speed V) pair of a
scenario: the tow point P moves at V through still air (the Galilean equivalent of a model
tethered to a fixed point in a wind tunnel), the reel holds L, the model's surfaces are fixed
at zero.  Two independent ways to decide whether the case is laterally stable:

(a) simulation (:func:`sim_growth`): the full nonlinear plant is started at the equilibrium
    with a small lateral perturbation (a yaw-rate kick) and run; the growth rate of the lateral
    oscillation is the slope of log |peak| of the vehicle's lateral position against time
    (least squares over the successive extrema after an initial transient);
(b) eigenvalues (:func:`lateral_eigen`): the plant's ``derivative`` is linearized at the
    equilibrium with central differences *on the constraint manifold* (see
    :func:`reduced_jacobian`), and the least-damped lateral oscillatory eigenvalue is taken.

For each length the critical speed is where the growth rate / the real part changes sign
(:func:`critical_speed`: bracket on a speed grid, then bisect).

Linearization on the constraint manifold
----------------------------------------
The plant's state is Cartesian: positions and velocities of the n masses, the attitude
quaternion and the body rates (the actuator states are left out: the surfaces are held at
zero and the actuator is not driven by the rest of the state, so its 6 stable eigenvalues
would only add to the list).  Positions are taken relative to the tow point P (the tug flies
straight at constant speed through uniform air, so the dynamics do not depend on where along
the path it is).  The state obeys 2n + 1 constraints: n segment lengths |d_s| = r_s, their
time derivatives d_s . d_s' = 0 (reel held), and |q| = 1.  The kernel enforces the
constraints at acceleration level, so drift off the manifold is not damped: a Jacobian of the
full 6n + 7 state has 2n + 1 spurious zero eigenvalues (Jordan pairs for the lengths, one
for the quaternion norm), which a numerical Jacobian smears into +-sqrt(eps) pairs.  Instead
the constraint Jacobian C (numerical, (2n+1) x (6n+7)) is computed at the equilibrium, an
orthonormal basis U of its null space (the tangent space of the manifold, dimension 4n + 6 =
the minimal coordinates) is taken from the SVD, and the reduced matrix A = U^T J U is built
from directional central differences J u_k.  The flow preserves the manifold, so J maps the
tangent space into itself; ``invariance`` = |J U - U A| / |J U| measures that (round-off
level when the equilibrium and the kernel agree).

Lateral / longitudinal split: the equilibrium is symmetric in the vertical plane through the
tow direction, so mirroring y -> -y (positions, velocities: y components; quaternion:
(q0, -q1, q2, -q3); rates (-p, q, -r)) maps solutions to solutions and the linear system
splits into symmetric (longitudinal) and antisymmetric (lateral) modes.  A mode is lateral
when its eigenvector (mapped back to the full state) lies in the antisymmetric subspace.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from .core import dynamics as dyn
from .core.atmosphere import G0
from .core.config import load_scenario
from .core.plant import Plant, quat_to_matrix
from .core.trim import TrimError, trim_by_angles


class StabilityError(RuntimeError):
    pass


# --------------------------------------------------------------------------- cases
def case_overrides(length_m: float, speed_mps: float) -> list[str]:
    return [f"cable.length_m={float(length_m)!r}", f"tug.speed_mps={float(speed_mps)!r}"]


def check_scenario(cfg) -> None:
    """The analysis needs a steady, symmetric reference flight: say why a scenario is not one."""
    if cfg.tug.maneuvers:
        raise StabilityError("tug.maneuvers: the stability analysis needs straight and level towing (no maneuvers)")
    if cfg.reel.profile != "hold":
        raise StabilityError(f"reel.profile: must be 'hold' (the tether length is held), got {cfg.reel.profile!r}")
    if cfg.flow.wind_ned_mps[1] != 0.0:
        raise StabilityError("flow.wind_ned_mps: a side wind breaks the lateral symmetry of the equilibrium")
    if cfg.flow.model != "uniform":
        raise StabilityError("flow.model: the wind-tunnel analysis uses uniform flow")


def load_case(path: str, length_m: float, speed_mps: float, overrides=None):
    """The scenario at ``path`` with the tether length and the wind (= tow point) speed of one case."""
    cfg = load_scenario(path, list(overrides or []) + case_overrides(length_m, speed_mps))
    check_scenario(cfg)
    return cfg


@dataclass
class Equilibrium:
    alpha: float
    theta: float
    tension_N: float
    theta_t: float            # cable elevation at the vehicle (rad, from the trailing direction)
    residual: float           # max |acceleration| of the dynamic equations at the state (m/s^2)


def passive_equilibrium(plant: Plant, alpha_bounds=(-0.5, 0.5), tol: float = 1e-12) -> Equilibrium:
    """Symmetric equilibrium of the model with every surface fixed at zero.

    The wind-tunnel model has no controls: its pitch attitude at equilibrium is the alpha at
    which the aerodynamic pitching moment balances the moment of the tether tension.  The
    trim solver finds, for a given alpha, the deflections that balance the moments; a 1-D root
    search on alpha for zero elevator gives the passive equilibrium.  The root does not depend
    on the control effectiveness (at the root the surfaces are at zero), so the search runs on
    a stand-in plant with a unit pitching/rolling/yawing moment per radian of deflection and no
    control force (so that intermediate iterates stay inside the actuator limits and a model
    without controls can be trimmed); the state found is then set on ``plant``.  Roll, yaw,
    sideslip and the lateral deflections are zero by symmetry.
    """
    from scipy.optimize import brentq

    cfg = plant.cfg
    veh = dataclasses.replace(cfg.vehicle, CL_de=0.0, CY_dr=0.0, Cm_de=1.0e3, Cn_dr=1.0e3, Cl_da=1.0e3)
    act = dataclasses.replace(cfg.actuator, max_deflection_rad=1.0, aileron_max_deflection_rad=None, gain=1.0, scale_error=0.0)
    stand_in = Plant(dataclasses.replace(cfg, vehicle=veh, actuator=act), g=plant.g)

    def de(alpha):
        try:
            res = trim_by_angles(stand_in, alpha, 0.0, 0.0)
        except TrimError as exc:
            raise StabilityError(f"no passive equilibrium: trim at alpha={math.degrees(alpha):.2f} deg failed: {exc}")
        return float(res.deflections[1])

    a0, a1 = alpha_bounds
    f0, f1 = de(a0), de(a1)
    if f0 * f1 > 0:
        raise StabilityError(f"no passive equilibrium with |alpha| < {math.degrees(a1):.0f} deg "
                             f"(V = {cfg.tug.speed_mps:g} m/s, L = {cfg.cable.length_m:g} m)")
    alpha = brentq(de, a0, a1, xtol=tol, rtol=4 * np.finfo(float).eps, maxiter=200)
    res = trim_by_angles(stand_in, alpha, 0.0, 0.0)
    if np.max(np.abs(res.deflections)) > 1e-8:
        raise StabilityError(f"passive equilibrium: residual deflections {res.deflections}")
    plant.set_state(res.positions, res.velocities, res.quat, np.zeros(3), np.zeros(6), stand_in.seglen, 0.0)
    plant.set_command(np.zeros(3))
    dy = plant.derivative(plant.t, plant.y)
    n = plant.n
    resid = float(np.max(np.abs(dy[3 * n:6 * n]))) if n else 0.0
    resid = max(resid, float(np.max(np.abs(dy[6 * n + 4:6 * n + 7]))))
    return Equilibrium(alpha=float(alpha), theta=float(res.euler[1]), tension_N=float(res.tension_vehicle_N),
                       theta_t=float(res.theta_t), residual=resid)


# --------------------------------------------------------------------------- linearization
def _split(plant: Plant, z):
    n = plant.n
    return z[:3 * n].reshape(n, 3), z[3 * n:6 * n].reshape(n, 3), z[6 * n:6 * n + 4], z[6 * n + 4:6 * n + 7]


def _P(plant: Plant, t: float):
    ts = plant.tug.raw(t)
    return ts[18:21].copy(), ts[21:24].copy()


def reduced_state(plant: Plant) -> np.ndarray:
    """z = (X - P, V, q, omega): the plant's state without actuators, positions relative to P."""
    n = plant.n
    P, _ = _P(plant, plant.t)
    z = plant.y[:6 * n + 7].copy()
    z[:3 * n] = (plant.X - P).ravel()
    return z


def f_reduced(plant: Plant, t: float, z: np.ndarray) -> np.ndarray:
    """dz/dt from ``Plant.derivative`` (actuators held at the plant's current actuator state)."""
    n = plant.n
    P, vP = _P(plant, t)
    y = plant.y.copy()
    y[:6 * n + 7] = z
    y[:3 * n] = (z[:3 * n].reshape(n, 3) + P).ravel()
    dy = plant.derivative(t, y)
    dz = dy[:6 * n + 7].copy()
    dz[:3 * n] = (dy[:3 * n].reshape(n, 3) - vP).ravel()
    return dz


def constraints(plant: Plant, t: float, z: np.ndarray) -> np.ndarray:
    """(|d_s|^2 - r_s^2, d_s . d_s' - r_s r_s', |q|^2 - 1): 2n + 1 constraint functions."""
    n = plant.n
    X, V, q, w = _split(plant, z)
    P, vP = _P(plant, t)
    qn = q / np.linalg.norm(q)
    R = quat_to_matrix(qn)
    rho = plant.vehp[dyn.V_RHOX:dyn.V_RHOZ + 1]
    att = X[0] + R @ rho
    vatt = V[0] - vP + R @ np.cross(w, rho)
    pts = np.vstack([att[None, :], X[1:], np.zeros((1, 3))])
    vel = np.vstack([vatt[None, :], V[1:] - vP, np.zeros((1, 3))])
    d = np.diff(pts, axis=0)
    dd = np.diff(vel, axis=0)
    L, Ld, _ = plant.reel(t)
    r = plant.seglen.copy()
    r[n - 1] = L - float(plant.seglen[:n - 1].sum())
    rd = np.zeros(n)
    rd[n - 1] = Ld
    return np.concatenate([(d ** 2).sum(axis=1) - r ** 2, (d * dd).sum(axis=1) - r * rd, [q @ q - 1.0]])


def _scales(plant: Plant, z: np.ndarray) -> np.ndarray:
    """Finite-difference step per state component (positions m, velocities m/s, q, rad/s)."""
    n = plant.n
    L = max(plant.cfg.cable.length_m, 1e-3)
    V = max(np.linalg.norm(z[3 * n:3 * n + 3]), 1.0)
    s = np.empty_like(z)
    s[:3 * n] = L
    s[3 * n:6 * n] = V
    s[6 * n:6 * n + 4] = 1.0
    s[6 * n + 4:] = V / L
    return s


@dataclass
class Linearization:
    A: np.ndarray            # reduced (4n+6) x (4n+6)
    U: np.ndarray            # (6n+7) x (4n+6) orthonormal tangent basis (in scaled coordinates)
    scale: np.ndarray        # state scaling: z = z* + diag(scale) U w
    eigvals: np.ndarray
    eigvecs_full: np.ndarray  # (6n+7) x (4n+6), physical units
    lateral_fraction: np.ndarray
    invariance: float
    full_eigvals: np.ndarray | None = None


def lateral_mask(n: int) -> np.ndarray:
    """Antisymmetric (lateral) components of z = (X, V, q, omega) under the mirror y -> -y."""
    m = np.zeros(6 * n + 7, bool)
    m[1:3 * n:3] = True
    m[3 * n + 1:6 * n:3] = True
    m[6 * n + 1] = m[6 * n + 3] = True      # q1, q3
    m[6 * n + 4] = m[6 * n + 6] = True      # p, r
    return m


def reduced_jacobian(plant: Plant, eps: float = 1e-6, full: bool = False) -> Linearization:
    """Jacobian of ``Plant.derivative`` at the plant's state, restricted to the constraint manifold.

    Works in scaled coordinates z = z* + diag(s) x so that positions, velocities, quaternion and
    rates have comparable steps.  ``full=True`` also returns the eigenvalues of the
    unprojected Jacobian (for diagnostics and tests).
    """
    t = plant.t
    z0 = reduced_state(plant)
    s = _scales(plant, z0)
    m = z0.size
    # constraint Jacobian (scaled)
    C = np.zeros((2 * plant.n + 1, m))
    for k in range(m):
        e = np.zeros(m)
        e[k] = eps * s[k]
        C[:, k] = (constraints(plant, t, z0 + e) - constraints(plant, t, z0 - e)) / (2 * eps)
    _u, sv, vt = np.linalg.svd(C)
    rank = int(np.sum(sv > 1e-8 * sv[0]))
    if rank != 2 * plant.n + 1:
        raise StabilityError(f"constraint Jacobian has rank {rank}, expected {2 * plant.n + 1}")
    U = vt[rank:].T
    JU = np.zeros_like(U)
    for k in range(U.shape[1]):
        dz = eps * s * U[:, k]
        JU[:, k] = (f_reduced(plant, t, z0 + dz) - f_reduced(plant, t, z0 - dz)) / (2 * eps) / s
    A = U.T @ JU
    inv = float(np.linalg.norm(JU - U @ A) / max(np.linalg.norm(JU), 1e-300))
    lam, W = np.linalg.eig(A)
    vec = (U @ W) * s[:, None]
    mask = lateral_mask(plant.n)
    # fraction of the eigenvector (scaled coordinates) in the lateral subspace
    vs = U @ W
    frac = (np.abs(vs[mask]) ** 2).sum(axis=0) / (np.abs(vs) ** 2).sum(axis=0)
    fe = None
    if full:
        J = np.zeros((m, m))
        for k in range(m):
            e = np.zeros(m)
            e[k] = eps * s[k]
            J[:, k] = (f_reduced(plant, t, z0 + e) - f_reduced(plant, t, z0 - e)) / (2 * eps) / s
        fe = np.linalg.eigvals(J)
    return Linearization(A=A, U=U, scale=s, eigvals=lam, eigvecs_full=vec, lateral_fraction=frac,
                         invariance=inv, full_eigvals=fe)


@dataclass
class ModeResult:
    growth: float          # real part (1/s)
    omega: float           # imaginary part (rad/s)
    frequency_hz: float
    lateral_fraction: float
    extra: dict = field(default_factory=dict)


def lateral_eigen(cfg, min_omega: float = 1e-3, g: float = G0) -> ModeResult:
    """Least-damped lateral oscillatory eigenvalue of the case ``cfg`` (a ScenarioConfig).

    Oscillatory = |Im| > ``min_omega``.  ``extra['max_real_lateral']`` is the largest real part of
    the non-oscillatory lateral eigenvalues (a divergence would show there, not in ``growth``).
    """
    plant = Plant(cfg, g=g)
    eq = passive_equilibrium(plant)
    lin = reduced_jacobian(plant)
    lat = (lin.lateral_fraction > 0.5) & (np.abs(lin.eigvals.imag) > min_omega)
    if not np.any(lat):
        raise StabilityError("no lateral oscillatory mode")
    lam = lin.eigvals[lat]
    k = int(np.argmax(lam.real))
    l = lam[k]
    real_lat = lin.eigvals[(lin.lateral_fraction > 0.5) & ~(np.abs(lin.eigvals.imag) > min_omega)]
    return ModeResult(growth=float(l.real), omega=abs(float(l.imag)), frequency_hz=abs(float(l.imag)) / (2 * math.pi),
                      lateral_fraction=float(lin.lateral_fraction[lat][k]),
                      extra={"equilibrium": eq, "invariance": lin.invariance, "eigvals": lin.eigvals,
                             "lateral_fraction": lin.lateral_fraction,
                             "max_real_lateral": float(real_lat.real.max()) if real_lat.size else -math.inf})


# --------------------------------------------------------------------------- simulation
@dataclass(frozen=True)
class SimSettings:
    """Numerical options of the simulation method (not physical data)."""
    kick_yaw_rate_radps: float = 0.002  # initial lateral perturbation: yaw-rate added at t = 0
    settle_s: float = 20.0              # extrema before this time are not fitted (other modes decay)
    window_s: float = 40.0              # fitted time window after settle_s
    sample_dt_s: float = 0.01           # output sampling of the lateral position
    max_amplitude_m: float = 0.1        # stop early (and fit what was recorded) beyond this excursion
    min_extrema: int = 6                # fewer fitted extrema than this is an error


def find_extrema(t: np.ndarray, y: np.ndarray):
    """Local extrema of a sampled signal, refined by a parabola through the three samples."""
    d0 = y[1:-1] - y[:-2]
    d1 = y[2:] - y[1:-1]
    k = np.nonzero(d0 * d1 < 0)[0] + 1
    te, ye = [], []
    h = t[1] - t[0]
    for i in k:
        a, b, c = y[i - 1], y[i], y[i + 1]
        den = a - 2 * b + c
        if den == 0:
            te.append(t[i])
            ye.append(b)
            continue
        s = 0.5 * (a - c) / den
        te.append(t[i] + s * h)
        ye.append(b - 0.25 * (a - c) * s)
    return np.array(te), np.array(ye)


def fit_envelope(te: np.ndarray, ye: np.ndarray):
    """(growth rate 1/s, frequency Hz) from successive extrema: least squares on log |y_k| vs t_k."""
    A = np.log(np.abs(ye))
    sigma, _c = np.polyfit(te, A, 1)
    half = np.median(np.diff(te))
    return float(sigma), float(0.5 / half)


def sim_growth(cfg, settings: SimSettings = SimSettings(), g: float = G0) -> ModeResult:
    """Growth rate of the lateral oscillation in a run of the nonlinear plant.

    Start: the passive equilibrium with the yaw rate kicked by ``kick_yaw_rate_radps``.  Signal:
    the vehicle c.g.'s lateral position relative to the tow point.  Fit: slope of log |peak|
    over the extrema in [settle_s, settle_s + window_s]; if the oscillation grows past
    ``max_amplitude_m`` the run stops and the fit uses the extrema of the later half of the
    record (the sign is what the boundary search needs; it is unambiguous there).
    """
    s = settings
    plant = Plant(cfg, g=g)
    eq = passive_equilibrium(plant)
    w = plant.omega.copy()
    w[2] += s.kick_yaw_rate_radps
    plant.set_state(plant.X.copy(), plant.V.copy(), plant.quat.copy(), w, plant.act.copy(), plant.seglen.copy(), 0.0)
    nsub = int(round(s.sample_dt_s / plant.h))
    if nsub < 1 or abs(nsub * plant.h - s.sample_dt_s) > 1e-9 * s.sample_dt_s:
        raise StabilityError(f"sample_dt_s {s.sample_dt_s} is not a multiple of the plant step {plant.h}")
    t_end = s.settle_s + s.window_s
    nmax = int(math.ceil(t_end / s.sample_dt_s))
    ts = np.empty(nmax + 1)
    ys = np.empty(nmax + 1)
    ts[0] = 0.0
    ys[0] = plant.X[0, 1] - plant.tug.raw(0.0)[19]
    k = 0
    early = False
    while k < nmax:
        plant.step(nsub)
        k += 1
        ts[k] = plant.t
        ys[k] = plant.X[0, 1] - plant.tug.raw(plant.t)[19]
        if abs(ys[k]) > s.max_amplitude_m:
            early = True
            break
    ts, ys = ts[:k + 1], ys[:k + 1]
    te, ye = find_extrema(ts, ys)
    if not early:
        sel = te >= s.settle_s
    else:
        sel = te >= 0.5 * ts[-1]
        if sel.sum() < s.min_extrema:
            sel = np.arange(te.size) >= te.size - s.min_extrema
    if sel.sum() < s.min_extrema:
        raise StabilityError(f"only {int(sel.sum())} extrema to fit (run of {ts[-1]:.1f} s)")
    sigma, f = fit_envelope(te[sel], ye[sel])
    return ModeResult(growth=sigma, omega=2 * math.pi * f, frequency_hz=f, lateral_fraction=1.0,
                      extra={"equilibrium": eq, "n_extrema": int(sel.sum()), "t_end": float(ts[-1]),
                             "stopped_early": early, "max_excursion_m": float(np.max(np.abs(ys)))})


# --------------------------------------------------------------------------- critical speed
@dataclass
class CriticalSpeed:
    speed_mps: float                 # nan when no stable -> unstable crossing in the range
    status: str                      # ok | multiple_crossings | stable_in_range | unstable_at_vmin | error
    frequency_hz: float
    evaluations: int
    grid: list = field(default_factory=list)      # [(speed, growth)] of the bracketing grid
    history: list = field(default_factory=list)   # [(speed, growth)] of the bisection
    message: str = ""


def speed_grid(vmin: float, vmax: float, n: int) -> np.ndarray:
    """Geometric grid: growth rates scale roughly with speed, so equal ratios resolve equally."""
    return np.geomspace(vmin, vmax, max(int(n), 2))


def critical_speed(growth_at, vmin: float, vmax: float, n_grid: int = 8, rtol: float = 1e-3,
                   max_iter: int = 60) -> CriticalSpeed:
    """Lowest speed in [vmin, vmax] where ``growth_at(V).growth`` changes from < 0 to >= 0.

    Bracket on a geometric grid, then bisect until the bracket is narrower than ``rtol`` x speed;
    the result is the linear interpolation of the growth rate in the last bracket.
    """
    grid = []
    res = {}
    for V in speed_grid(vmin, vmax, n_grid):
        r = growth_at(float(V))
        res[float(V)] = r
        grid.append((float(V), r.growth))
    n_eval = len(grid)
    signs = [gr >= 0 for _v, gr in grid]
    crossings = [i for i in range(len(grid) - 1) if not signs[i] and signs[i + 1]]
    if signs[0]:
        return CriticalSpeed(math.nan, "unstable_at_vmin", math.nan, n_eval, grid,
                             message=f"laterally unstable already at {vmin:g} m/s")
    if not crossings:
        return CriticalSpeed(math.nan, "stable_in_range", math.nan, n_eval, grid,
                             message=f"laterally stable from {vmin:g} to {vmax:g} m/s")
    i = crossings[0]
    status = "ok" if sum(1 for j in range(len(grid) - 1) if signs[j] != signs[j + 1]) == 1 else "multiple_crossings"
    (a, ga), (b, gb) = grid[i], grid[i + 1]
    rb = res[b]
    hist = []
    for _ in range(max_iter):
        if b - a <= rtol * a:
            break
        m = 0.5 * (a + b)
        r = growth_at(m)
        n_eval += 1
        hist.append((m, r.growth))
        if r.growth >= 0:
            b, gb, rb = m, r.growth, r
        else:
            a, ga = m, r.growth
    V = a + (b - a) * (-ga) / (gb - ga) if gb != ga else 0.5 * (a + b)
    return CriticalSpeed(float(V), status, rb.frequency_hz, n_eval, grid, hist)


# --------------------------------------------------------------------------- boundary (parallel)
@dataclass(frozen=True)
class BoundaryTask:
    path: str
    overrides: tuple
    length_m: float
    method: str                      # "sim" | "eig"
    vmin: float
    vmax: float
    n_grid: int
    rtol: float
    sim: SimSettings = SimSettings()


def run_task(task: BoundaryTask):
    """One length, one method: (task, CriticalSpeed).  Top level, so spawn workers can import it."""
    def growth_at(V):
        cfg = load_case(task.path, task.length_m, V, task.overrides)
        if task.method == "sim":
            return sim_growth(cfg, task.sim)
        return lateral_eigen(cfg)

    try:
        cs = critical_speed(growth_at, task.vmin, task.vmax, task.n_grid, task.rtol)
    except (StabilityError, TrimError, FloatingPointError) as exc:
        cs = CriticalSpeed(math.nan, "error", math.nan, 0, message=f"{type(exc).__name__}: {exc}")
    return task, cs


@dataclass
class BoundaryRow:
    length_m: float
    sim: CriticalSpeed
    eig: CriticalSpeed

    @property
    def rel_diff(self) -> float:
        a, b = self.sim.speed_mps, self.eig.speed_mps
        return abs(a - b) / b if math.isfinite(a) and math.isfinite(b) else math.nan


def stability_boundary(path: str, lengths, vmin: float, vmax: float, overrides=(), jobs: int = 1,
                       n_grid: int = 8, rtol: float = 1e-3, sim: SimSettings = SimSettings(),
                       progress=None, scheduler: str | None = None) -> list[BoundaryRow]:
    """Critical speed by simulation and by eigenvalues for every tether length.

    The 2 x len(lengths) tasks run on the campaign engine (``tow_sim.campaign.engine``): a Dask
    LocalCluster of ``jobs`` worker processes (kernels warmed once per worker), or the cluster at
    ``scheduler``; ``jobs=1`` without a scheduler: in this process.  ``progress(done, total, task,
    result)`` is called after each task.
    """
    # fail early, in the caller, on a bad scenario
    load_case(path, float(lengths[0]), float(vmin), overrides)
    tasks = [BoundaryTask(path, tuple(overrides), float(L), m, float(vmin), float(vmax), int(n_grid), float(rtol), sim)
             for L in lengths for m in ("sim", "eig")]
    out: dict = {}
    total = len(tasks)
    if jobs <= 1 and not scheduler:
        for k, t in enumerate(tasks):
            t, cs = run_task(t)
            out[(t.length_m, t.method)] = cs
            if progress:
                progress(k + 1, total, t, cs)
    else:
        from .campaign.engine import cluster, map_unordered

        with cluster(None if scheduler else min(int(jobs), total), scheduler) as client:
            for k, (j, res) in enumerate(map_unordered(client, run_task, tasks, key_prefix="stability")):
                if isinstance(res, BaseException):
                    t = tasks[j]
                    res = (t, CriticalSpeed(math.nan, "error", math.nan, 0,
                                            message=f"worker: {type(res).__name__}: {res}"))
                t, cs = res
                out[(t.length_m, t.method)] = cs
                if progress:
                    progress(k + 1, total, t, cs)
    return [BoundaryRow(float(L), out[(float(L), "sim")], out[(float(L), "eig")]) for L in lengths]

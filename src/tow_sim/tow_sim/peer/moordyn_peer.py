"""The peer problem translated to MoorDyn v2 (PyPI ``moordyn``): input file, a run.

Frame.  MoorDyn is run in a frame M that translates with the tow point's *initial* velocity
U0 = V (1, 0, 0) (NED) and is rotated by 180 deg about north (x_M = N, y_M = -E, z_M = up,
MoorDyn's z-up convention).  In M the air streams at -U0: a uniform "current"
(``Currents 1``, the same velocity at every depth), so MoorDyn's stationary initial-condition
solver finds the steady towed shape with P held fixed.  After that P is a coupled point
driven from Python with the problem's velocity minus U0.  Positions relative to P are the
same in both frames (up to the rotation), which is what is compared.

"Water".  MoorDyn computes drag, weight and buoyancy only on the submerged part of a line, so
the whole system is put deep below MoorDyn's free surface (P at z_M = -5 km, sea bed at
-30 km) and the fluid density is set to the air density.  Air has no buoyancy effect worth
modelling, but MoorDyn has one: its weight per length is g (w - rho_w A), A = pi d^2 / 4
(Line.cpp ``W[i][2] = -g * (m_i - v_i * rho_w)``), 0.086 % less than mu g.  tow_sim has
none, so the MoorDyn gravity is raised to g' = g mu / (mu - rho A) (line weight = mu g
exactly, masses unchanged) and the end point gets the displacement volume
M (1 - g / g') / rho that cancels the extra weight of the point mass (Point.cpp
``Fnet = ... g * (pointV * rho_w - pointM)``).  Added mass: Ca = CaAx = 0 and point Ca = 0.

Drag.  ``Cd = C_n`` (on d l) and ``CdAx = piCf / pi`` (on pi d l).  MoorDyn lumps the drag
at the nodes with the node's own velocity and a node tangent (central difference
r[i+1] - r[i-1]; the end nodes: their segment), over half the adjacent segments (Line.cpp
``getStateDeriv``); tow_sim per segment with the segment's direction and mean velocity, half
to each end.  This is the only difference between the two discrete problems: masses (half
segments at the nodes, the end mass plus half a segment at the end node), weights, the
constraint/stiff-spring chain and P's path are the same, which the drag-free control run
shows (the codes then agree to 1e-4 of the excursion, MoorDyn's stretch).  Both lumpings are
second order and converge to the same continuum; MoorDyn's node quadrature across the kinks of
the polygon has the larger error constant (steady shape at n = 20: 0.34 m from its n = 160
shape, tow_sim 0.09 m), and at n = 20 it dominates the cross-code difference (docs/performance.md).

Axial stiffness.  MoorDyn's cable is elastic; ``EA`` is chosen so that the strain stays below
about 1e-4 (the default 2e7 N: ~2e-5 at the ~400 N of this problem), with internal damping
given as a fraction of critical (``BA = -zeta``).  The stiff axial mode sets MoorDyn's stable
time step (~ l sqrt(mu / EA)); tow_sim's constraints have no such mode.

Diagnostic.  :class:`SegmentDragRun` makes MoorDyn solve tow_sim's discrete problem (its
drag lumping fed through MoorDyn's external flow input): the codes then agree to 2e-4..4e-4
of the excursion at n = 10 and 20.  It is not the peer comparison.

Driving P.  MoorDyn moves a coupled point linearly within a coupling step from the position
and velocity passed to ``Step`` (Point::updateFairlead, r = r0 + v tau); the velocity passed is
the chord (x(t+h) - x(t)) / h of the exact path, so P is exact at every coupling instant.
"""
from __future__ import annotations

import contextlib
import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass

import numpy as np

from .problem import TowProblem

R_NED_TO_M = np.diag([1.0, -1.0, -1.0])
P_DEPTH_M = 5000.0
WATER_DEPTH_M = 30000.0


@dataclass(frozen=True)
class MoorDynSettings:
    EA_N: float = 2.0e7
    damping_ratio: float = 0.5      # axial internal damping, fraction of critical
    scheme: str = "RK4"
    threshIC: float = 1e-7
    TmaxIC: float = 200.0
    dtIC: float = 0.5


def weight_compensation(problem: TowProblem) -> tuple[float, float]:
    """(g', end-point volume) that make MoorDyn's submerged weights equal mu g and M g."""
    A = math.pi / 4.0 * problem.diameter_m ** 2
    rho = problem.air_density
    mu = problem.mass_per_length_kg_m
    g = problem.gravity_mps2
    g2 = g * mu / (mu - rho * A)
    vol = problem.end_mass_kg * (1.0 - g / g2) / rho
    return g2, vol


def input_text(problem: TowProblem, n: int, dt: float, st: MoorDynSettings = MoorDynSettings(),
               end_guess_M: np.ndarray | None = None, end_mass_kg: float | None = None,
               external_flow: bool = False) -> str:
    """MoorDyn v2 input.  ``end_mass_kg`` replaces the end point's *mass* only (its weight is
    kept at M g through the displacement volume): the light-mass relaxation run.
    ``external_flow``: the air velocity at every node is set from Python (``WaveKin 1``, no
    current file): :class:`SegmentDragRun`."""
    p = problem
    g2, vol = weight_compensation(p)
    m_end = p.end_mass_kg
    if end_mass_kg is not None:
        # g2 (V rho - m) = -g M  ->  V = (m - g M / g2) / rho  (negative: a sinker)
        m_end = float(end_mass_kg)
        vol = (m_end - p.gravity_mps2 * p.end_mass_kg / g2) / p.air_density
    L = p.length_m
    P_M = np.array([0.0, 0.0, -P_DEPTH_M])
    if end_guess_M is None:   # a straight guess, trailing 20 deg below P (without drag: straight below)
        a = math.radians(20.0 if p.cable_drag else 90.0)
        end_guess_M = P_M + L * np.array([-math.cos(a), 0.0, -math.sin(a)])
    x, y, z = (float(v) for v in end_guess_M)
    cdn = p.normal_cd if p.cable_drag else 0.0
    cdt = p.tangential_picf / math.pi if p.cable_drag else 0.0
    return f"""--------------------- MoorDyn Input File ------------------------------------
tow-sil peer problem (tow_sim.peer): towed cable in air, end point mass, P coupled
----------------------- LINE TYPES ------------------------------------------
TypeName   Diam    Mass/m     EA         BA/-zeta    EI         Cd     Ca     CdAx    CaAx
(name)     (m)     (kg/m)     (N)        (N-s/-)     (N-m^2)    (-)    (-)    (-)     (-)
cable  {p.diameter_m!r}  {p.mass_per_length_kg_m!r}  {st.EA_N!r}  {-st.damping_ratio!r}  0.0  {cdn!r}  0.0  {cdt!r}  0.0
---------------------- POINTS --------------------------------
ID    Attachment  X       Y       Z       Mass   Volume  CdA    Ca
(#)   (-)         (m)     (m)     (m)     (kg)   (m^3)   (m^2)  (-)
1     Free      {x!r}  {y!r}  {z!r}  {m_end!r}  {float(vol)!r}  0.0  0.0
2     Coupled   {float(P_M[0])!r}  {float(P_M[1])!r}  {float(P_M[2])!r}  0.0  0.0  0.0  0.0
---------------------- LINES ----------------------------------------
ID   LineType   AttachA  AttachB  UnstrLen  NumSegs  LineOutputs
(#)   (name)     (#)      (#)       (m)       (-)     (-)
1     cable      1        2        {L!r}   {int(n)}     -
---------------------- OPTIONS -----------------------------------------
0             writeLog
{dt!r}        dtM
{st.scheme}   tScheme
{g2!r}        g
{float(p.air_density)!r}  rho
{WATER_DEPTH_M!r}  WtrDpth
{"1             WaveKin" + chr(10) + "0             Currents" if external_flow else "1             Currents"}
{st.dtIC!r}   dtIC
{st.TmaxIC!r} TmaxIC
{st.threshIC!r}  threshIC
0             ICgenDynamic
1             disableOutTime
------------------------- need this line --------------------------------------
"""


def current_text(problem: TowProblem) -> str:
    u = [float(v) for v in R_NED_TO_M @ (-problem.motion.velocity(0.0))]
    rows = "\n".join(f"{z!r} {u[0]!r} {u[1]!r} {u[2]!r}" for z in (-2.0 * WATER_DEPTH_M, 0.0))
    return ("--------------------- MoorDyn steady currents File ----------------------------------\n"
            "uniform air stream of the tow-sil peer problem (MoorDyn frame moving with P's initial velocity)\n"
            "z (m), ux (m/s), uy (m/s), uz (m/s)\n" + rows + "\n")


@contextlib.contextmanager
def quiet_stdout(enabled: bool = True):
    """MoorDyn's C++ core prints its banner and log to the process's stdout: silence fd 1."""
    if not enabled:
        yield
        return
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def stable_dt(problem: TowProblem, n: int, st: MoorDynSettings = MoorDynSettings(), factor: float = 0.7) -> float:
    """A MoorDyn step below the stability limit of the stiff axial mode: factor * l sqrt(mu/EA)
    (RK4 was seen stable at 0.73 and unstable at 1.5 times l sqrt(mu/EA) for n = 20)."""
    l = problem.length_m / n
    return factor * l * math.sqrt(problem.mass_per_length_kg_m / st.EA_N)


@dataclass
class Trajectory:
    t: np.ndarray            # (k,)
    rel: np.ndarray          # (k, 3) end mass relative to P, NED
    nodes0: np.ndarray       # (n+1, 3) initial nodes relative to P (end mass first), NED
    wall_s: float = 0.0      # wall time of the stepping only
    steps: int = 0
    max_strain: float = 0.0  # largest segment strain at t = 0
    relax: dict | None = None
    cpu_s: float = 0.0       # process CPU time of the stepping only


class MoorDynRun:
    """A MoorDyn instance of the problem in its own temporary directory (MoorDyn writes
    ``<input>.out`` next to its input), initialised without MoorDyn's IC solver
    (``Init_NoIC``: MoorDyn 2.7's IC generation runs without currents, i.e. without the air
    stream, so it cannot find a towed shape).  P rests at P_M0 until :meth:`advance`."""

    external_flow = False

    def __init__(self, problem: TowProblem, n: int, dt: float, st: MoorDynSettings = MoorDynSettings(),
                 end_mass_kg: float | None = None, quiet: bool = True):
        import moordyn
        self.md = moordyn
        self.p = problem
        self.n = n
        self.dt = dt
        self._tmp = tempfile.TemporaryDirectory(prefix="tow_peer_md_")
        d = self._tmp.name
        self.path = os.path.join(d, "towed.txt")
        with open(self.path, "w") as fh:
            fh.write(input_text(problem, n, dt, st, end_mass_kg=end_mass_kg, external_flow=self.external_flow))
        with open(os.path.join(d, "current_profile.txt"), "w") as fh:
            fh.write(current_text(problem))
        self.U0 = problem.motion.velocity(0.0)
        self.P_M0 = np.array([0.0, 0.0, -P_DEPTH_M])
        self.path_ned = problem.path()
        self.P_ned0 = self.path_ned.position(0.0)
        with quiet_stdout(quiet):
            self.sys = moordyn.Create(self.path)
            self.line = moordyn.GetLine(self.sys, 1)
            self.end = moordyn.GetPoint(self.sys, 1)
            err = moordyn.Init_NoIC(self.sys, list(self.P_M0), [0.0, 0.0, 0.0])
        if err != 0:
            raise RuntimeError(f"MoorDyn Init_NoIC failed ({err})")
        self.t = 0.0          # problem time (P's motion); MoorDyn's own clock is not used
        self.moving = False

    def P_M(self, t: float) -> np.ndarray:
        if not self.moving:
            return self.P_M0.copy()
        return R_NED_TO_M @ (self.path_ned.position(t) - self.P_ned0 - self.U0 * t) + self.P_M0

    def positions_M(self) -> np.ndarray:
        return np.array([self.md.GetLineNodePos(self.line, i) for i in range(self.n + 1)])

    def velocities_M(self) -> np.ndarray:
        return np.array([self.md.GetLineNodeVel(self.line, i) for i in range(self.n + 1)])

    def nodes_rel_ned(self) -> np.ndarray:
        return (self.positions_M() - self.P_M(self.t)) @ R_NED_TO_M   # R symmetric, R R = I

    def end_rel_ned(self) -> np.ndarray:
        return R_NED_TO_M @ (np.asarray(self.md.GetPointPos(self.end)) - self.P_M(self.t))

    def strain(self) -> np.ndarray:
        l = np.linalg.norm(np.diff(self.positions_M(), axis=0), axis=1)
        return l / (self.p.length_m / self.n) - 1.0

    def hold(self, h: float) -> None:
        """Step h with P at rest in the frame M (P towed at U0): relaxation."""
        self.md.Step(self.sys, list(self.P_M0), [0.0, 0.0, 0.0], 0.0, h)

    def advance(self, h: float) -> None:
        """Step h with P on the problem's path (exact chord velocity of the path over h)."""
        self.moving = True
        x0 = self.P_M(self.t)
        x1 = self.P_M(self.t + h)
        self.md.Step(self.sys, list(x0), list((x1 - x0) / h), self.t, h)
        self.t += h

    def serialize(self) -> bytes:
        return self.md.Serialize(self.sys)

    def deserialize(self, blob: bytes) -> None:
        self.md.Deserialize(self.sys, blob)

    def close(self) -> None:
        if self.sys is not None:
            with quiet_stdout():
                self.md.Close(self.sys)
            self.sys = None
        self._tmp.cleanup()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class SegmentDragRun(MoorDynRun):
    """A diagnostic, not the peer: MoorDyn made to solve *tow_sim's* discrete problem.

    The two discrete problems differ only in the drag lumping (module docstring).  Here MoorDyn
    gets the air velocity of every node from Python (``WaveKin 1``), chosen every ``flow_dt``
    so that MoorDyn's own node drag (its node tangent and velocity, ``Cd``, ``CdAx``) equals
    tow_sim's lumped drag at that node: half of each adjacent segment's Eq. (10) drag, with the
    segment's direction and the mean velocity of its ends -- written here independently of
    ``tow_sim.core``.  Between updates the node's own velocity still enters MoorDyn's drag
    (only the correction is held), so the drag damping stays implicit in MoorDyn's scheme.
    What is left between the two codes is then the solver: constraint tensions and RK4 vs
    stiff springs and MoorDyn's scheme.  Not an independent check of the drag lumping."""

    external_flow = True
    # update interval of the flow (s).  The held correction is a first-order error: lateral
    # step at n = 10, 0.5/1/2/5 ms: 0.022/0.037/0.072/0.18 % of the excursion from tow_sim
    FLOW_DT = 1e-3

    def __init__(self, problem: TowProblem, n: int, dt: float, st: MoorDynSettings = MoorDynSettings(),
                 end_mass_kg: float | None = None, quiet: bool = True, flow_dt: float | None = None):
        super().__init__(problem, n, dt, st, end_mass_kg, quiet)
        p = problem
        self.flow_dt = self.FLOW_DT if flow_dt is None else flow_dt
        self.U_air = R_NED_TO_M @ (-p.motion.velocity(0.0))   # the air in the frame M
        self.k = 0.5 * p.air_density * p.diameter_m * p.length_m / n
        self.kk = np.full(n + 1, self.k)
        self.kk[0] = self.kk[-1] = 0.5 * self.k                 # MoorDyn's end nodes: half a segment
        self._init_flow()

    def _init_flow(self) -> None:
        self.md.ExternalWaveKinInit(self.sys)
        self.nk = len(self.md.ExternalWaveKinGetCoordinates(self.sys))   # line nodes, then points

    def deserialize(self, blob: bytes) -> None:
        super().deserialize(blob)
        self._init_flow()

    def segment_lumped_drag(self, r: np.ndarray, v: np.ndarray) -> np.ndarray:
        """tow_sim's node drag (n+1, 3) for node positions r and velocities v (frame M)."""
        p = self.p
        d = np.diff(r, axis=0)
        e = d / np.linalg.norm(d, axis=1)[:, None]
        rv = 0.5 * (v[1:] + v[:-1]) - self.U_air
        vt = np.sum(rv * e, axis=1)
        vc = rv - vt[:, None] * e
        f = -self.k * (p.normal_cd * np.linalg.norm(vc, axis=1)[:, None] * vc
                       + p.tangential_picf * (np.abs(vt) * vt)[:, None] * e)
        F = np.zeros((self.n + 1, 3))
        F[:-1] += 0.5 * f
        F[1:] += 0.5 * f
        return F

    def set_flow(self) -> np.ndarray:
        """Set every node's air velocity so that MoorDyn's node drag is tow_sim's; returns it."""
        p = self.p
        r, v = self.positions_M(), self.velocities_M()
        F = self.segment_lumped_drag(r, v)
        q = np.empty_like(r)                      # MoorDyn's node tangents (Line.cpp)
        q[1:-1] = r[2:] - r[:-2]
        q[0] = r[1] - r[0]
        q[-1] = r[-1] - r[-2]
        q /= np.linalg.norm(q, axis=1)[:, None]
        # invert  F = kk (C_n |w_p| w_p + piCf |w_q| w_q),  w = U - v
        Fq = np.sum(F * q, axis=1)
        Fp = F - Fq[:, None] * q
        Fpm = np.maximum(np.linalg.norm(Fp, axis=1), 1e-300)
        wq = np.sign(Fq) * np.sqrt(np.abs(Fq) / (self.kk * p.tangential_picf))
        wp = Fp / np.sqrt(self.kk * p.normal_cd * Fpm)[:, None]
        U = v + wq[:, None] * q + wp
        rows = [[float(c) for c in u] for u in U] + [[float(c) for c in self.U_air]] * (self.nk - self.n - 1)
        self.md.ExternalWaveKinSet(self.sys, rows, [[0.0, 0.0, 0.0]] * self.nk, self.t)
        return F

    def _sub(self, h: float):
        m = max(1, int(math.ceil(h / self.flow_dt - 1e-9)))
        return m, h / m

    def hold(self, h: float) -> None:
        m, hs = self._sub(h)
        for _ in range(m):
            self.set_flow()
            super().hold(hs)

    def advance(self, h: float) -> None:
        m, hs = self._sub(h)
        for _ in range(m):
            self.set_flow()
            super().advance(hs)


def relax_segment_drag(problem: TowProblem, n: int, dt: float, st: MoorDynSettings = MoorDynSettings(),
                       state: bytes | None = None, light_mass_kg: float = 3.0, hold_s: float = 8.0) -> tuple[bytes, dict]:
    """:class:`SegmentDragRun`'s steady state: from MoorDyn's own (``state`` or :func:`relax`),
    ``hold_s`` of relaxation with a light end mass of the same weight.  (The held flow correction
    keeps a residual node speed of ~1e-3 m/s, so this one stops on time, not on a tolerance.)"""
    if state is None:
        state, _info = relax(problem, n, dt, st)
    with SegmentDragRun(problem, n, dt, st, end_mass_kg=light_mass_kg) as r:
        r.deserialize(state)
        r.hold(hold_s)
        vmax = float(np.abs(r.velocities_M()).max())
        return r.serialize(), {"relax_time_s": hold_s, "max_node_speed_mps": vmax}


def relax(problem: TowProblem, n: int, dt: float, st: MoorDynSettings = MoorDynSettings(),
          light_mass_kg: float = 0.5, chunk_s: float = 0.5, tol_mps: float = 1e-5,
          max_s: float = 120.0) -> tuple[bytes, dict]:
    """MoorDyn's own steady towed state, by dynamic relaxation in the air stream.

    The heavy end mass makes the towed system's slowest mode lightly damped (decay time
    ~15 s), so the relaxation runs a copy whose end point has the mass ``light_mass_kg`` and
    the same *weight* (the steady state does not depend on the mass: no accelerations),
    until every node's speed in the frame M is below ``tol_mps``.  Returns MoorDyn's
    serialized state (same topology as the real instance) and diagnostics.
    """
    with MoorDynRun(problem, n, dt, st, end_mass_kg=light_mass_kg) as r:
        t = 0.0
        vmax = math.inf
        while t < max_s:
            r.hold(chunk_s)
            t += chunk_s
            vmax = float(np.abs(r.velocities_M()).max())
            if vmax < tol_mps:
                break
        if vmax >= tol_mps:
            raise RuntimeError(f"MoorDyn relaxation did not converge in {max_s} s (max node speed {vmax:.3g} m/s)")
        return r.serialize(), {"relax_time_s": t, "max_node_speed_mps": vmax}


def run(problem: TowProblem, n: int, dt: float, sample_dt: float = 0.01, t_end: float | None = None,
        st: MoorDynSettings = MoorDynSettings(), state: bytes | None = None,
        coupling_dt: float = 0.01, segment_drag: bool = False) -> Trajectory:
    """Run the problem from MoorDyn's relaxed state (``state`` from :func:`relax` with the same
    n and scheme, or relaxed here).  P is passed to MoorDyn every ``coupling_dt`` (<= sample_dt,
    dividing it); ``wall_s``/``cpu_s`` time the stepping only.  ``segment_drag``: the
    diagnostic :class:`SegmentDragRun` (``state`` from :func:`relax_segment_drag`)."""
    t_end = problem.duration_s if t_end is None else t_end
    ns = int(round(t_end / sample_dt))
    nc = max(1, int(round(sample_dt / min(coupling_dt, sample_dt))))
    hc = sample_dt / nc
    info = None
    if state is None:
        state, info = (relax_segment_drag if segment_drag else relax)(problem, n, dt, st)
    with (SegmentDragRun if segment_drag else MoorDynRun)(problem, n, dt, st) as r:
        r.deserialize(state)
        nodes0 = r.nodes_rel_ned()
        strain0 = float(np.abs(r.strain()).max())
        ts = np.empty(ns + 1)
        rel = np.empty((ns + 1, 3))
        ts[0], rel[0] = 0.0, r.end_rel_ned()
        # the path of P is evaluated before timing (quadrature in Python)
        for k in range(ns * nc + 1):
            r.path_ned.position(k * hc)
        wall = cpu = 0.0
        for k in range(1, ns + 1):
            w0, c0 = time.perf_counter(), time.process_time()
            for _j in range(nc):
                r.advance(hc)
            wall += time.perf_counter() - w0
            cpu += time.process_time() - c0
            ts[k] = k * sample_dt
            rel[k] = r.end_rel_ned()
    steps = ns * nc * int(math.ceil(hc / dt - 1e-9))
    tr = Trajectory(ts, rel, nodes0, wall, steps, strain0, info)
    tr.cpu_s = cpu
    return tr

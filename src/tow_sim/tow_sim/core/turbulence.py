"""Dryden turbulence (MIL-F-8785C), a frozen field along the flight path (no rclpy, no I/O).

Spectra (spatial frequency Omega, rad/m; one-sided, integral over [0, inf) = sigma^2):
    Phi_u(Omega) = sigma_u^2 (2 L_u / pi) / (1 + (L_u Omega)^2)
    Phi_v(Omega) = sigma_v^2 (L_v / pi) (1 + 3 (L_v Omega)^2) / (1 + (L_v Omega)^2)^2     (w alike)
i.e. the correlations R_u = sigma^2 exp(-x/L), R_v = sigma^2 exp(-x/L) (1 - x/(2L)).

Intensities and scale lengths (MIL-F-8785C 3.7.2.1-3.7.2.2, the forms MIL-HDBK-1797 repeats):
  * low altitude, h < 1000 ft: sigma_w = 0.1 W20 (W20 = 15/30/45 kt light/moderate/severe),
    sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4, L_w = h, L_u = L_v = h / (0.177 +
    0.000823 h)^1.2 (h in ft, h >= 10 ft);
  * medium/high altitude, h >= 2000 ft: sigma_u = sigma_v = sigma_w from the probability-of-
    exceedance table (Fig. 7: light 1e-2, moderate 1e-3, severe 1e-5), L = 1750 ft;
  * in between: sigma and L interpolated linearly in h between the two at 1000 and 2000 ft.
Or the scenario gives sigma (u, v, w) and the scale lengths directly.

The field is one-dimensional and frozen (Taylor): gust(xi) with xi the distance along the tug's
air path, xi = V t + (r - r_tug) . e, e the unit vector of the tug's air velocity; so a point d
metres behind the tug sees what the tug saw d / V earlier, the cable and the vehicle the same
gusts (ASSUMPTION: no variation across the path; u along e, v to its right in the horizontal,
w completing the triad, down for level flight).  Each component is sampled exactly (the
continuous Gauss-Markov process at spacing dxi, its shaping filter discretised exactly, Van
Loan) with a burn-in of 20 scale lengths from rest; the kernel interpolates linearly.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Optional

import numpy as np

from tow_runtime.config import spec

FT = 0.3048
KT = 0.514444
#: MIL-F-8785C Fig. 7 (high-altitude intensities, ft/s) against altitude (ft); columns the
#: probabilities of exceedance 2e-1, 1e-1, 1e-2 (light), 1e-3 (moderate), 1e-4, 1e-5 (severe), 1e-6
POE_ALT_FT = (500, 1750, 3750, 7500, 15000, 25000, 35000, 45000, 55000, 65000, 75000, 80000)
POE_TABLE_FTPS = (
    (3.2, 2.2, 1.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    (4.2, 3.6, 3.3, 1.6, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    (6.6, 6.9, 7.4, 6.7, 4.6, 2.7, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0),
    (8.6, 9.6, 10.6, 10.1, 8.0, 6.6, 5.0, 4.2, 2.7, 0.0, 0.0, 0.0),
    (11.8, 13.0, 16.0, 15.1, 11.6, 9.7, 8.1, 8.2, 7.9, 4.9, 3.2, 2.1),
    (15.6, 17.6, 23.0, 23.6, 22.1, 20.0, 16.0, 15.1, 12.1, 7.9, 6.2, 5.1),
    (18.7, 21.5, 28.4, 30.2, 30.7, 31.0, 25.2, 23.1, 17.5, 10.7, 8.4, 7.2),
)
SEVERITY = {"light": (2, 15.0), "moderate": (3, 30.0), "severe": (5, 45.0)}   # (table row, W20 kt)


@dataclass(frozen=True, kw_only=True)
class TurbulenceConfig:
    """``disturbance.turbulence``: Dryden turbulence, a frozen field along the flight path."""

    model: Literal["dryden"] = spec(doc="dryden: MIL-F-8785C Dryden spectra")
    intensity: Optional[Literal["light", "moderate", "severe"]] = spec(
        None, doc="MIL-F-8785C intensity (low altitude W20 = 15/30/45 kt; above 2000 ft the exceedance table at 1e-2/1e-3/1e-5)")
    sigma_mps: Optional[tuple[float, ...]] = spec(None, length=3, ge=0.0, doc="instead of intensity: sigma_u, sigma_v, sigma_w (m/s)")
    scale_lengths_m: Optional[tuple[float, ...]] = spec(None, length=3, gt=0.0, doc="with sigma_mps: L_u, L_v, L_w (m)")
    altitude_m: Optional[float] = spec(None, gt=0.0, le=25000.0, doc="altitude of the intensity / scale-length model (m); default the tug's initial altitude",
                                       assumption="one altitude for the whole run (the tug's initial altitude by default)")
    start_s: float = spec(0.0, ge=0.0, doc="time the turbulence is switched on (s); the field is frozen, the vehicle enters it where it is")
    resolution_m: float = spec(0.5, gt=0.0, le=10.0, doc="sample spacing of the field along the path (m); linear interpolation between samples")

    def validate(self):
        if (self.intensity is None) == (self.sigma_mps is None):
            raise ValueError(f"intensity: give either intensity or sigma_mps (+ scale_lengths_m) ({self.intensity})")
        if (self.sigma_mps is None) != (self.scale_lengths_m is None):
            raise ValueError(f"scale_lengths_m: sigma_mps and scale_lengths_m go together ({self.scale_lengths_m})")


def _poe_sigma_ftps(row: int, h_ft: float) -> float:
    return float(np.interp(h_ft, POE_ALT_FT, POE_TABLE_FTPS[row]))


def dryden_parameters(intensity: str, altitude_m: float) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """((sigma_u, sigma_v, sigma_w) m/s, (L_u, L_v, L_w) m) of MIL-F-8785C at an altitude."""
    row, w20 = SEVERITY[intensity]
    h = max(altitude_m / FT, 10.0)

    def low(hf):
        sw = 0.1 * w20 * KT / FT                      # ft/s
        k = 0.177 + 0.000823 * hf
        su = sw / k ** 0.4
        return (su, su, sw), (hf / k ** 1.2, hf / k ** 1.2, hf)

    def high(hf):
        s = _poe_sigma_ftps(row, hf)
        return (s, s, s), (1750.0, 1750.0, 1750.0)

    if h <= 1000.0:
        s, L = low(h)
    elif h >= 2000.0:
        s, L = high(h)
    else:
        f = (h - 1000.0) / 1000.0
        (s1, L1), (s2, L2) = low(1000.0), high(2000.0)
        s = tuple((1 - f) * a + f * b for a, b in zip(s1, s2))
        L = tuple((1 - f) * a + f * b for a, b in zip(L1, L2))
    return tuple(x * FT for x in s), tuple(x * FT for x in L)


def psd_u(omega, sigma: float, L: float):
    """Dryden Phi_u (one-sided, (m/s)^2 per rad/m)."""
    x = (L * np.asarray(omega, float)) ** 2
    return sigma ** 2 * (2.0 * L / math.pi) / (1.0 + x)


def psd_vw(omega, sigma: float, L: float):
    """Dryden Phi_v = Phi_w form (one-sided)."""
    x = (L * np.asarray(omega, float)) ** 2
    return sigma ** 2 * (L / math.pi) * (1.0 + 3.0 * x) / (1.0 + x) ** 2


def _discrete(A: np.ndarray, B: np.ndarray, d: float):
    """Exact discretisation (A_d, Q_d) of dx/dxi = A x + B eta (unit white noise), Van Loan."""
    from scipy.linalg import expm
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = B @ B.T
    M[n:, n:] = A.T
    E = expm(M * d)
    Ad = E[n:, n:].T
    Qd = Ad @ E[:n, n:]
    return Ad, 0.5 * (Qd + Qd.T)


def component_model(kind: str, sigma: float, L: float):
    """(A, B, C) of the shaping filter in xi: u first order, v/w second order."""
    if kind == "u":
        return (np.array([[-1.0 / L]]), np.array([[sigma * math.sqrt(2.0 / L)]]), np.array([[1.0]]))
    K = sigma * math.sqrt(L)
    A = np.array([[0.0, 1.0], [-1.0 / L ** 2, -2.0 / L]])
    B = np.array([[0.0], [1.0]])
    C = (K / L ** 2) * np.array([[1.0, math.sqrt(3.0) * L]])
    return A, B, C


def sample_component(kind: str, sigma: float, L: float, n: int, d: float, rng) -> np.ndarray:
    """n samples at spacing d of one Dryden component (exact discrete process, vectorised with
    scipy.signal.lfilter), after a burn-in of 20 L from rest."""
    from scipy.signal import lfilter, ss2tf
    if sigma == 0.0:
        return np.zeros(n)
    A, B, C = component_model(kind, sigma, L)
    Ad, Qd = _discrete(A, B, d)
    m = A.shape[0]
    Lc = np.linalg.cholesky(Qd + 1e-300 * np.eye(m)) if m > 1 else np.sqrt(Qd)
    burn = int(math.ceil(20.0 * L / d))
    w = rng.standard_normal((m, n + burn))
    y = np.zeros(n + burn)
    for j in range(m):
        num, den = ss2tf(Ad, Lc[:, j:j + 1], C, np.zeros((1, 1)))
        y += lfilter(num[0], den, w[j])
    # y_k = C x_k with x_{k+1} = Ad x_k + Lc n_k: the transfer C (zI - Ad)^-1 Lc (num[0] = 0)
    return y[burn:]


def field(cfg_turb: TurbulenceConfig, altitude_m: float, xi0: float, xi1: float, seed: int):
    """(sigma, L, dxi, samples (N, 3)) of the field over [xi0, xi1] (m along the path)."""
    if cfg_turb.intensity is not None:
        sig, L = dryden_parameters(cfg_turb.intensity, cfg_turb.altitude_m or altitude_m)
    else:
        sig, L = tuple(cfg_turb.sigma_mps), tuple(cfg_turb.scale_lengths_m)
    span = xi1 - xi0
    d = max(cfg_turb.resolution_m, span / 4.0e6)          # at most 4e6 samples (96 MB)
    n = int(math.ceil(span / d)) + 2
    ss = np.random.SeedSequence(entropy=int(seed), spawn_key=(0x7B0, 1))
    rngs = [np.random.default_rng(s) for s in ss.spawn(3)]
    data = np.empty((n, 3))
    for c, kind in enumerate(("u", "v", "w")):
        data[:, c] = sample_component(kind, sig[c], L[c], n, d, rngs[c])
    return sig, L, d, data


def flow_tail(cfg, seed: int) -> np.ndarray:
    """The turbulence part appended to the plant's flow parameter vector (dynamics.F_TURB...)."""
    from . import dynamics as dyn
    t = cfg.disturbance.turbulence
    V = cfg.tug.speed_mps
    xi0 = -(cfg.cable.length_m + cfg.reel.max_length_m + 200.0)
    xi1 = V * cfg.sim.duration_s + 200.0
    _sig, _L, d, data = field(t, cfg.tug.initial_altitude_m, xi0, xi1, seed)
    head = np.zeros(dyn.F_TURB_DATA - dyn.NFLOW)
    head[dyn.F_TURB - dyn.NFLOW] = 1.0
    head[dyn.F_TURB_T0 - dyn.NFLOW] = t.start_s
    head[dyn.F_TURB_V - dyn.NFLOW] = V
    head[dyn.F_TURB_XI0 - dyn.NFLOW] = xi0
    head[dyn.F_TURB_DXI - dyn.NFLOW] = d
    head[dyn.F_TURB_N - dyn.NFLOW] = data.shape[0]
    return np.concatenate([head, data.ravel()])

"""Dryden turbulence (tow_sim.core.turbulence) against closed forms written again here, term by
term (issue 15, mutation testing): the MIL-F-8785C / MIL-HDBK-1797 spectra, the shaping filters'
frequency responses (|G(j Omega)|^2 / pi = Phi), the exact discretisation against the matrix
exponential and the stationary covariance (Lyapunov: the discrete process keeps sigma^2), the
sampled process against a state recursion of the same noise (an independent implementation of
"the exact Gauss-Markov process with a 20 L burn-in from rest"), the intensity / scale-length
model in its three altitude bands, the field's layout and seeding, the plant's parameter tail.
Deterministic, < 2 s of CPU."""
import math

import numpy as np
import pytest
from scipy.linalg import expm, solve_continuous_lyapunov

from tow_sim.core import dynamics as dyn
from tow_sim.core import turbulence as TB

FT, KT = 0.3048, 0.514444


# ----------------------------------------------------------------------------- the spectra
def _phi_u(om, s, L):          # MIL-HDBK-1797 (one-sided, spatial frequency rad/m)
    return s * s * 2.0 * L / math.pi / (1.0 + (L * om) ** 2)


def _phi_vw(om, s, L):
    return s * s * L / math.pi * (1.0 + 3.0 * (L * om) ** 2) / (1.0 + (L * om) ** 2) ** 2


OMEGA = np.array([0.0, 1e-4, 3e-3, 0.01, 0.07, 0.5, 2.0, 30.0])


@pytest.mark.parametrize("s,L", [(1.0, 1.0), (2.5, 533.4), (0.7, 30.0)])
def test_psd_values_are_the_mil_hdbk_1797_forms(s, L):
    assert TB.psd_u(OMEGA, s, L) == pytest.approx(_phi_u(OMEGA, s, L), rel=1e-13)
    assert TB.psd_vw(OMEGA, s, L) == pytest.approx(_phi_vw(OMEGA, s, L), rel=1e-13)
    # Omega = 0: Phi_u(0) = 2 sigma^2 L / pi, Phi_v(0) = sigma^2 L / pi; Phi_v peaks above its
    # low-frequency value (the (1 + 3 x) / (1 + x)^2 bump, max 9/8 at x = 1/3)
    assert TB.psd_u(0.0, s, L) == pytest.approx(2 * s * s * L / math.pi, rel=1e-14)
    assert TB.psd_vw(0.0, s, L) == pytest.approx(s * s * L / math.pi, rel=1e-14)
    assert TB.psd_vw(1.0 / (math.sqrt(3.0) * L), s, L) == pytest.approx(9.0 / 8.0 * s * s * L / math.pi, rel=1e-12)


@pytest.mark.parametrize("kind", ["u", "v"])
@pytest.mark.parametrize("s,L", [(1.0, 1.0), (2.2, 533.4), (0.4, 20.0)])
def test_shaping_filter_has_the_dryden_spectrum(kind, s, L):
    """Unit white noise through G = C (j Omega I - A)^-1 B: one-sided Phi = |G|^2 / pi."""
    A, B, C = TB.component_model(kind, s, L)
    ref = _phi_u if kind == "u" else _phi_vw
    assert A.shape == ((1, 1) if kind == "u" else (2, 2)) and B.shape[1] == 1 and C.shape[0] == 1
    for om in OMEGA:
        G = (C @ np.linalg.solve(1j * om * np.eye(A.shape[0]) - A, B))[0, 0]
        assert abs(G) ** 2 / math.pi == pytest.approx(ref(om, s, L), rel=1e-12), om
    # the stationary variance of the state-space process is sigma^2 (Lyapunov A P + P A' + B B' = 0)
    P = solve_continuous_lyapunov(A, -B @ B.T)
    assert (C @ P @ C.T)[0, 0] == pytest.approx(s * s, rel=1e-12)
    assert np.all(np.linalg.eigvals(A).real < 0)               # stable, poles at -1/L
    assert np.linalg.eigvals(A).real == pytest.approx(-1.0 / L, rel=1e-6)


# ----------------------------------------------------------------------------- discretisation
def _quad_Q(A, B, d, n=200):
    """int_0^d e^{A s} B B' e^{A' s} ds by the composite Simpson rule (independent of Van Loan)."""
    ss = np.linspace(0.0, d, n + 1)
    vals = np.array([expm(A * x) @ B @ B.T @ expm(A * x).T for x in ss])
    w = np.ones(n + 1)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    return np.tensordot(w, vals, axes=1) * d / (3 * n)


@pytest.mark.parametrize("kind", ["u", "v"])
@pytest.mark.parametrize("d", [0.5, 7.0])
def test_van_loan_discretisation_is_exact(kind, d):
    s, L = 1.7, 40.0
    A, B, C = TB.component_model(kind, s, L)
    Ad, Qd = TB._discrete(A, B, d)
    assert Ad == pytest.approx(expm(A * d), rel=1e-12, abs=1e-15)
    assert Qd == pytest.approx(_quad_Q(A, B, d), rel=1e-9, abs=1e-15)
    assert np.array_equal(Qd, Qd.T)
    # stationarity: P = Ad P Ad' + Qd keeps the variance sigma^2 from sample to sample
    P = solve_continuous_lyapunov(A, -B @ B.T)
    assert Ad @ P @ Ad.T + Qd == pytest.approx(P, rel=1e-10, abs=1e-12 * np.abs(P).max())
    if kind == "u":          # first order: a = exp(-d/L), Qd = sigma^2 (1 - a^2)
        a = math.exp(-d / L)
        assert Ad[0, 0] == pytest.approx(a, rel=1e-13)
        assert Qd[0, 0] == pytest.approx(s * s * (1 - a * a), rel=1e-12)


def _recursion(kind, s, L, n, d, seed):
    """x_{k+1} = Ad x_k + chol(Qd) n_k from x_0 = 0, y_k = C x_k, the first ceil(20 L / d)
    samples dropped; the same normals (shape (m, n + burn)) as the module draws."""
    A, B, C = TB.component_model(kind, s, L)
    Ad = expm(A * d)
    P = solve_continuous_lyapunov(A, -B @ B.T)
    Lc = np.linalg.cholesky(P - Ad @ P @ Ad.T)
    m = A.shape[0]
    burn = math.ceil(20.0 * L / d)
    w = np.random.default_rng(seed).standard_normal((m, n + burn))
    x = np.zeros(m)
    y = np.empty(n + burn)
    for k in range(n + burn):
        y[k] = (C @ x)[0]
        x = Ad @ x + Lc @ w[:, k]
    return y[burn:]


@pytest.mark.parametrize("kind,s,L,d", [("u", 1.3, 12.0, 0.5), ("v", 2.0, 9.0, 0.7), ("v", 0.8, 3.3, 0.25)])
def test_sampled_component_is_the_exact_discrete_process(kind, s, L, d):
    n = 700
    y = TB.sample_component(kind, s, L, n, d, np.random.default_rng(11))
    ref = _recursion(kind, s, L, n, d, 11)
    assert y.shape == (n,)
    assert y == pytest.approx(ref, rel=1e-9, abs=1e-9 * s)
    assert np.std(y) > 0.3 * s                     # not a zero or a scaled-down field


def test_zero_intensity_component_is_zero():
    rng = np.random.default_rng(1)
    state = rng.bit_generator.state
    y = TB.sample_component("v", 0.0, 100.0, 17, 0.5, rng)
    assert y.shape == (17,) and not y.any()
    assert rng.bit_generator.state == state       # no draws: the other components' streams unchanged


# ----------------------------------------------------------------------------- MIL-F-8785C parameters
# MIL-F-8785C Fig. 7 (ft/s) at 1750 and 3750 ft: light (1e-2), moderate (1e-3), severe (1e-5)
FIG7 = {"light": (6.9, 7.4), "moderate": (9.6, 10.6), "severe": (17.6, 23.0)}
W20 = {"light": 15.0, "moderate": 30.0, "severe": 45.0}


def _low(intensity, h):
    sw = 0.1 * W20[intensity] * KT / FT
    k = 0.177 + 0.000823 * h
    return (sw / k ** 0.4, sw / k ** 0.4, sw), (h / k ** 1.2, h / k ** 1.2, h)


def _high(intensity, h):      # between 1750 and 3750 ft
    a, b = FIG7[intensity]
    s = a + (b - a) * (h - 1750.0) / 2000.0
    return (s, s, s), (1750.0, 1750.0, 1750.0)


@pytest.mark.parametrize("intensity", ["light", "moderate", "severe"])
def test_intensity_and_scale_length_in_the_three_altitude_bands(intensity):
    def si(p):
        return tuple(x * FT for x in p[0]), tuple(x * FT for x in p[1])

    for h_ft in (10.0, 300.0, 999.0, 1000.0):                               # low altitude
        s, L = TB.dryden_parameters(intensity, h_ft * FT)
        ws, wL = si(_low(intensity, h_ft))
        assert s == pytest.approx(ws, rel=1e-12) and L == pytest.approx(wL, rel=1e-12), h_ft
    for h_ft in (2000.0, 2000.5, 3000.0, 3750.0):                           # medium/high altitude
        s, L = TB.dryden_parameters(intensity, h_ft * FT)
        ws, wL = si(_high(intensity, h_ft))
        assert s == pytest.approx(ws, rel=1e-12) and L == pytest.approx(wL, rel=1e-12), h_ft
    for h_ft in (1000.5, 1250.0, 1500.0, 1999.0):                           # linear in between
        f = (h_ft - 1000.0) / 1000.0
        (s1, L1), (s2, L2) = _low(intensity, 1000.0), _high(intensity, 2000.0)
        s, L = TB.dryden_parameters(intensity, h_ft * FT)
        assert s == pytest.approx([((1 - f) * a + f * b) * FT for a, b in zip(s1, s2)], rel=1e-12), h_ft
        assert L == pytest.approx([((1 - f) * a + f * b) * FT for a, b in zip(L1, L2)], rel=1e-12), h_ft
    # below 10 ft the 10 ft values (MIL-F-8785C: h >= 10 ft)
    for a, b in zip(TB.dryden_parameters(intensity, 0.5), TB.dryden_parameters(intensity, 10.0 * FT)):
        assert a == pytest.approx(b, rel=1e-14)
    # continuity at both band edges
    for h_ft in (1000.0, 2000.0):
        lo, hi = TB.dryden_parameters(intensity, (h_ft - 1e-6) * FT), TB.dryden_parameters(intensity, (h_ft + 1e-6) * FT)
        assert lo[0] == pytest.approx(hi[0], rel=1e-6) and lo[1] == pytest.approx(hi[1], rel=1e-6)


def test_poe_table_interpolates_in_altitude_and_is_zero_where_the_figure_ends():
    assert TB._poe_sigma_ftps(3, 1750.0) == 9.6 and TB._poe_sigma_ftps(3, 2750.0) == pytest.approx(10.1)
    assert TB._poe_sigma_ftps(2, 80000.0) == 0.0 and TB._poe_sigma_ftps(5, 100.0) == 15.6   # clamped ends
    assert TB.SEVERITY["light"][0] == 2 and TB.SEVERITY["moderate"][0] == 3 and TB.SEVERITY["severe"][0] == 5


def test_config_needs_intensity_or_sigma_with_scale_lengths():
    C = TB.TurbulenceConfig
    C(model="dryden", intensity="light").validate()
    C(model="dryden", sigma_mps=(1.0, 1.0, 1.0), scale_lengths_m=(10.0, 10.0, 10.0)).validate()
    with pytest.raises(ValueError, match=r"^intensity: give either intensity or sigma_mps"):
        C(model="dryden").validate()
    with pytest.raises(ValueError, match=r"^intensity: give either .*\(light\)$"):
        C(model="dryden", intensity="light", sigma_mps=(1.0, 1.0, 1.0), scale_lengths_m=(1.0, 1.0, 1.0)).validate()
    with pytest.raises(ValueError, match=r"^scale_lengths_m: sigma_mps and scale_lengths_m go together \(None\)$"):
        C(model="dryden", sigma_mps=(1.0, 1.0, 1.0)).validate()
    assert C(model="dryden", intensity="light").start_s == 0.0 and C(model="dryden", intensity="light").resolution_m == 0.5


# ----------------------------------------------------------------------------- the field
def _cfg(**kw):
    return TB.TurbulenceConfig(model="dryden", **kw)


def test_field_layout_components_and_their_statistics():
    """1e6 m at 10 m (2e4 L_u): each column the process of its own component: the given sigma
    (within 5 %) and the normalised correlation at one scale length, u e^-1 = 0.368 and
    v, w e^-1 / 2 = 0.184 (R_v = sigma^2 e^-x/L (1 - x / 2L)), within 0.04."""
    sig, Ls = (1.0, 2.0, 0.5), (50.0, 50.0, 50.0)
    s, L, d, data = TB.field(_cfg(sigma_mps=sig, scale_lengths_m=Ls, resolution_m=10.0), 1234.0, -1000.0, 999000.0, 7)
    assert s == sig and L == Ls and d == 10.0
    assert data.shape == (math.ceil(1e6 / 10.0) + 2, 3)
    for c, want in enumerate((math.exp(-1.0), 0.5 * math.exp(-1.0), 0.5 * math.exp(-1.0))):
        y = data[:, c]
        assert y.std() == pytest.approx(sig[c], rel=0.05), c
        r = np.mean(y[:-5] * y[5:]) / np.mean(y * y)
        assert r == pytest.approx(want, abs=0.04), c
    # each column is its own stream (not one noise scaled)
    assert abs(np.corrcoef(data[:, 1], data[:, 2])[0, 1]) < 0.05


def test_field_parameters_from_the_intensity_and_the_altitude():
    # altitude_m of the config wins; without it the altitude passed (the tug's)
    s, L, _d, _x = TB.field(_cfg(intensity="moderate", altitude_m=100.0), 1000.0, 0.0, 50.0, 0)
    assert (s, L) == TB.dryden_parameters("moderate", 100.0)
    s, L, _d, _x = TB.field(_cfg(intensity="severe"), 1000.0, 0.0, 50.0, 0)
    assert (s, L) == TB.dryden_parameters("severe", 1000.0)
    # a span of more than 4e6 samples at the resolution: the spacing grows to span / 4e6
    _s, _L, d, data = TB.field(_cfg(sigma_mps=(0.0, 0.0, 0.0), scale_lengths_m=(1.0, 1.0, 1.0), resolution_m=0.5),
                               0.0, 0.0, 4.0e6, 0)
    assert d == 1.0 and data.shape == (4_000_002, 3) and not data.any()


def test_field_is_seeded_and_not_the_sensors_noise_streams():
    c = _cfg(sigma_mps=(1.0, 1.0, 1.0), scale_lengths_m=(5.0, 5.0, 5.0))
    a = TB.field(c, 0.0, 0.0, 300.0, 3)[3]
    assert np.array_equal(a, TB.field(c, 0.0, 0.0, 300.0, 3)[3])
    assert not np.allclose(a, TB.field(c, 0.0, 0.0, 300.0, 4)[3])
    # the sensors draw from SeedSequence(seed).spawn(k): the turbulence must not reuse those streams
    n, d = a.shape[0], 0.5
    for child in np.random.SeedSequence(3).spawn(8):
        same = TB.sample_component("u", 1.0, 5.0, n, d, np.random.default_rng(child))
        assert not np.allclose(a[:, 0], same)


def test_flow_tail_is_the_kernel_s_parameter_layout():
    from tow_sim.core.config import load_scenario
    cfg = load_scenario("config/scenarios/turbulence_moderate.yaml", ["disturbance.turbulence.start_s=1.25"])
    tail = TB.flow_tail(cfg, 5)
    t = cfg.disturbance.turbulence
    V, T = cfg.tug.speed_mps, cfg.sim.duration_s
    head = tail[:dyn.F_TURB_DATA - dyn.NFLOW]
    assert head[dyn.F_TURB - dyn.NFLOW] == 1.0 and head[dyn.F_TURB_T0 - dyn.NFLOW] == 1.25
    assert head[dyn.F_TURB_V - dyn.NFLOW] == V
    xi0, d, n = head[dyn.F_TURB_XI0 - dyn.NFLOW], head[dyn.F_TURB_DXI - dyn.NFLOW], head[dyn.F_TURB_N - dyn.NFLOW]
    # the field covers every point the cable can reach: from the longest cable behind the tug at t = 0
    # (cable + reel pay-out) to the tug's distance at the end, with a margin
    assert xi0 <= -(cfg.cable.length_m + cfg.reel.max_length_m) - 100.0
    assert xi0 + (n - 1) * d >= V * T + 100.0
    assert d == t.resolution_m
    s, L, d2, data = TB.field(t, cfg.tug.initial_altitude_m, xi0, V * T + 200.0, 5)
    assert d2 == d and data.shape[0] == n
    assert np.array_equal(tail[dyn.F_TURB_DATA - dyn.NFLOW:], data.ravel())      # (u, v, w) per sample
    assert len(tail) == dyn.F_TURB_DATA - dyn.NFLOW + 3 * int(n)


def test_flow_tail_without_an_altitude_uses_the_tug_s():
    from tow_sim.core.config import load_scenario
    cfg = load_scenario("config/scenarios/turbulence_moderate.yaml",
                        ["disturbance.turbulence.altitude_m=null", "tug.initial_altitude_m=300.0", "sim.duration_s=2.0"])
    tail = TB.flow_tail(cfg, 2)
    xi0 = tail[dyn.F_TURB_XI0 - dyn.NFLOW]
    data = TB.field(cfg.disturbance.turbulence, 300.0, xi0, cfg.tug.speed_mps * 2.0 + 200.0, 2)[3]
    assert np.array_equal(tail[dyn.F_TURB_DATA - dyn.NFLOW:], data.ravel())
    other = TB.field(cfg.disturbance.turbulence, 1000.0, xi0, cfg.tug.speed_mps * 2.0 + 200.0, 2)[3]
    assert not np.allclose(data, other)

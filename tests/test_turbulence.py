"""Dryden turbulence (tow_sim.core.turbulence): spectra of the sampled field against the
MIL-F-8785C forms, the intensity/scale-length model, the frozen field (the cable and the vehicle
see the gust the tug saw, delayed by their distance behind it / V), seeding, and the closed loop
untouched before the turbulence starts.  ~3 s of CPU."""
import math

import numpy as np
import pytest
from scipy.signal import welch

from tow_sim.core import dynamics as dyn
from tow_sim.core import turbulence as TB


@pytest.mark.parametrize("kind", ["u", "v"])
def test_sampled_field_has_the_dryden_spectrum(kind):
    """2^21 samples (1050 km, ~10^4 scale lengths) at 0.5 m, L = 100 m, sigma = 2 m/s; Welch
    (2^15-sample segments).  Tolerance: the variance within 3 %, the PSD averaged over each of six
    bands from 0.5/L to a fifth of the Nyquist frequency (aliasing of the Omega^-2 tail stays
    below 2 % there) within 8 % of the analytic form (measured: <= 2 % but the lowest band, 5 %)."""
    sigma, L, d = 2.0, 100.0, 0.5
    y = TB.sample_component(kind, sigma, L, 2 ** 21, d, np.random.default_rng(5))
    assert y.std() == pytest.approx(sigma, rel=0.03)
    f, P = welch(y, fs=1.0 / d, nperseg=2 ** 15)
    om, Pom = 2 * math.pi * f, P / (2 * math.pi)           # one-sided per rad/m
    ref = TB.psd_u(om, sigma, L) if kind == "u" else TB.psd_vw(om, sigma, L)
    edges = np.geomspace(0.5 / L, 0.2 * math.pi / d, 7)
    for lo, hi in zip(edges[:-1], edges[1:]):
        m = (om >= lo) & (om < hi)
        assert Pom[m].mean() / ref[m].mean() == pytest.approx(1.0, abs=0.08), (lo, hi)
    # the analytic forms integrate to sigma^2
    w = np.geomspace(1e-6, 1e4, 200001) / L
    for fn in (TB.psd_u, TB.psd_vw):
        assert np.trapezoid(fn(w, sigma, L), w) == pytest.approx(sigma ** 2, rel=2e-3)


def test_mil_f_8785c_intensities_and_scale_lengths():
    # medium/high altitude (>= 2000 ft): Fig. 7 row, L = 1750 ft; 1000 m = 3281 ft
    s, L = TB.dryden_parameters("moderate", 1000.0)
    assert s[0] == s[1] == s[2] == pytest.approx((9.6 + (3281 - 1750) / 2000 * 1.0) * 0.3048, rel=1e-3)
    assert L == pytest.approx((533.4, 533.4, 533.4))
    # low altitude: sigma_w = 0.1 W20, L_w = h
    s, L = TB.dryden_parameters("moderate", 100.0)
    h = 100.0 / 0.3048
    assert s[2] == pytest.approx(0.1 * 30 * 0.514444, rel=1e-9) and L[2] == pytest.approx(100.0)
    assert s[0] == pytest.approx(s[2] / (0.177 + 0.000823 * h) ** 0.4)
    assert L[0] == pytest.approx(100.0 / (0.177 + 0.000823 * h) ** 1.2)
    # light < moderate < severe
    assert TB.dryden_parameters("light", 1000.0)[0][0] < 3.16 < TB.dryden_parameters("severe", 1000.0)[0][0]


def _flow(seed=3):
    from tow_sim.core.config import load_scenario
    cfg = load_scenario("config/scenarios/turbulence_moderate.yaml")
    return np.concatenate([np.zeros(dyn.NFLOW), TB.flow_tail(cfg, seed)]), cfg


def test_frozen_field_along_the_path():
    flowp, cfg = _flow()
    V = cfg.tug.speed_mps
    g = dyn._gust.py_func
    for t, back in ((1.0, 35.0), (7.3, 50.0), (12.01, 3.0)):
        tug = np.zeros(31)
        tug[0:3] = (V * t, 0.0, -1000.0)
        tug[3:6] = (V, 0.0, 0.0)
        here = g(flowp, t, tug, 0.0, 0.0, 0.0, V * t - back, 4.0, -990.0)
        t2 = t - back / V                   # the tug was at this point back / V earlier
        tug2 = tug.copy()
        tug2[0] = V * t2
        there = g(flowp, t2, tug2, 0.0, 0.0, 0.0, V * t2, 0.0, -1000.0)
        assert here == pytest.approx(there, abs=1e-9)
        assert any(abs(x) > 1e-3 for x in here)
    # another seed, another field; the same seed, the same field
    f2, _ = _flow(4)
    tug[0:3] = (V * 5.0, 0.0, -1000.0)
    assert g(flowp, 5.0, tug, 0, 0, 0, 480.0, 0, -1000) != g(f2, 5.0, tug, 0, 0, 0, 480.0, 0, -1000)
    assert np.array_equal(_flow(3)[0], flowp)


def test_closed_loop_untouched_before_the_turbulence_starts():
    from tow_sim.closedloop import ClosedLoop
    from tow_sim.core.config import load_scenario
    sets = ["sim.duration_s=0.6"]
    a = ClosedLoop(load_scenario("config/scenarios/case1_lateral_maneuver.yaml", sets))
    b = ClosedLoop(load_scenario("config/scenarios/turbulence_moderate.yaml",
                                 sets + ["disturbance.turbulence.start_s=0.3"]))
    for k in range(60):
        ra, rb = a.tick(), b.tick()
        same = ra.out.flat.tobytes() == rb.out.flat.tobytes()
        assert same == (k < 30), k           # from t = 0.3 s the air velocity holds the gust

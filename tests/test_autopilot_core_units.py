"""Unit checks of the autopilot core's building blocks against hand results.

Written from the survivors of mutation testing (docs/testing.md): each test pins a behaviour
that the closed-loop tests exercise only on the shipped configuration (a static gain block, a
state reset, an integrator limit, the error messages that name the bad value).
"""
import math

import numpy as np
import pytest

from tow_autopilot.core.discrete import DiscreteTF, Integrator, _normalize, c2d

DT = 0.01


# --------------------------------------------------------------------------- _normalize / c2d
def test_normalize_trims_leading_zeros_and_scales_by_the_leading_denominator():
    num, den = _normalize([0, 0, 2, 4], [0, 2, 8])
    assert num.dtype == float and den.dtype == float
    assert num.tolist() == [1.0, 2.0] and den.tolist() == [1.0, 4.0]
    num, den = _normalize([0, 0], [1, 2])            # zero numerator stays [0]
    assert num.tolist() == [0.0] and den.tolist() == [1.0, 2.0]
    num, den = _normalize(3, 2)                        # scalars: a static gain 1.5
    assert num.tolist() == [1.5] and den.tolist() == [1.0]
    with pytest.raises(ValueError, match=r"^improper transfer function \(numerator degree > denominator degree\)$"):
        _normalize([1, 0, 0], [1, 1])


def test_c2d_first_order_lag_by_hand():
    a = 20.0                                           # a/(s + a)
    Ad, Bd, Cd, Dd = c2d([a], [1.0, a], DT, "zoh")
    # ZOH: y[k+1] = e^{-a dt} y[k] + (1 - e^{-a dt}) u[k]
    assert Ad.shape == (1, 1) and Bd.shape == (1, 1) and Cd.shape == (1, 1)
    assert Ad[0, 0] == pytest.approx(math.exp(-a * DT), rel=1e-12)
    assert (Cd @ Bd)[0, 0] == pytest.approx(1.0 - math.exp(-a * DT), rel=1e-12)
    assert Dd[0, 0] == 0.0
    # Tustin: pole (1 - a dt/2)/(1 + a dt/2), direct feed-through a dt/2/(1 + a dt/2)
    Ad, Bd, Cd, Dd = c2d([a], [1.0, a], DT, "tustin")
    assert Ad[0, 0] == pytest.approx((1 - a * DT / 2) / (1 + a * DT / 2), rel=1e-12)
    assert Dd[0, 0] == pytest.approx(a * DT / 2 / (1 + a * DT / 2), rel=1e-12)
    # the default is Tustin
    assert np.allclose(c2d([a], [1.0, a], DT)[0], Ad)


def test_c2d_static_gain_has_no_state():
    Ad, Bd, Cd, Dd = c2d([3.0], [2.0], DT, "tustin")
    assert Ad.shape == (0, 0) and Bd.shape == (0, 1) and Cd.shape == (1, 0) and Dd.shape == (1, 1)
    assert Dd[0, 0] == 1.5


def test_c2d_rejects_prewarp_at_or_above_nyquist_and_unknown_methods():
    wn = math.pi / DT                                  # w dt/2 = pi/2: tan is infinite
    with pytest.raises(ValueError, match=r"prewarp frequency .* rad/s above Nyquist for dt=0.01"):
        c2d([1.0], [1.0, 1.0], DT, "tustin", prewarp_radps=wn)
    c2d([1.0], [1.0, 1.0], DT, "tustin", prewarp_radps=0.99 * wn)     # just below: fine
    c2d([1.0], [1.0, 1.0], DT, "tustin", prewarp_radps=0.3 * wn)      # w dt/2 = 0.47 < pi/2 (x2 would not be)
    with pytest.raises(ValueError, match=r"^unknown discretisation method 'euler'$"):
        c2d([1.0], [1.0, 1.0], DT, "euler")


# --------------------------------------------------------------------------- DiscreteTF
def test_static_gain_block_steps_and_resets():
    g = DiscreteTF([3.0], [2.0], DT)
    assert g.x.shape == (0,) and g.y == 0.0 and g.dt == DT and g.method == "tustin"
    assert g.step(2.0) == 3.0 and g.y == 3.0
    assert g.output(-4.0) == -6.0
    g.reset(2.0)
    assert g.y == 3.0 and g.x.shape == (0,)
    assert g.dc_gain == 1.5


def test_first_order_block_output_step_and_reset():
    a = 20.0
    g = DiscreteTF([a], [1.0, a], DT, "zoh")
    assert g.y == 0.0 and g.x.tolist() == [0.0]
    assert g.output(1.0) == 0.0                        # no feed-through, state not advanced
    y = [g.step(1.0) for _ in range(3)]
    # ZOH of a unit step: 1 - e^{-a k dt} at the samples
    assert y == pytest.approx([0.0, 1 - math.exp(-a * DT), 1 - math.exp(-2 * a * DT)], rel=1e-12, abs=1e-15)
    assert g.y == y[-1]
    g.reset(2.0)                                       # steady state of a constant 2: y = 2
    assert g.y == pytest.approx(2.0, rel=1e-12) and g.output(2.0) == pytest.approx(2.0, rel=1e-12)
    assert g.step(2.0) == pytest.approx(2.0, rel=1e-12) and g.step(2.0) == pytest.approx(2.0, rel=1e-12)
    g.x = [0.5]
    assert g.x.tolist() == [0.5]


def test_second_order_block_reset_and_integrating_block():
    # G_c1-like lag-lead (order 2) with the Tustin realisation: reset gives the DC steady state
    g = DiscreteTF(np.polymul([1 / 0.6, 1], [1 / 5.35, 1]), np.polymul([10.0, 1], [0.01, 1]), DT)
    assert g.x.shape == (2,)
    g.reset(3.0)
    assert g.y == pytest.approx(3.0, rel=1e-9)          # DC gain 1
    assert all(g.step(3.0) == pytest.approx(3.0, rel=1e-9) for _ in range(5))
    # a pure integrator 1/s has no DC steady state: reset leaves x = 0 and y = D u0
    i = DiscreteTF([1.0], [1.0, 0.0], DT)
    i.x = [1.0]
    i.reset(4.0)
    assert i.x.tolist() == [0.0] and i.y == pytest.approx(i.D[0, 0] * 4.0)
    assert i.dc_gain == math.inf
    # order >= 2 pure integrator (1/s^2): same rule through the numpy branch
    i2 = DiscreteTF([1.0], [1.0, 0.0, 0.0], DT)
    i2.x = [1.0, 2.0]
    i2.reset(1.0)
    assert i2.x.tolist() == [0.0, 0.0]


# --------------------------------------------------------------------------- Integrator
def test_integrator_euler_and_trapezoidal_by_hand():
    e = Integrator(DT, gain=2.0, trapezoidal=False)
    assert (e.x, e.frozen) == (0.0, False)
    assert e.step(1.0) == pytest.approx(2.0 * DT) and e.step(3.0) == pytest.approx(2.0 * DT + 6.0 * DT)
    t = Integrator(DT, gain=2.0)
    assert t.step(1.0) == pytest.approx(2.0 * 0.5 * DT)              # (1 + 0)/2
    assert t.step(3.0) == pytest.approx(2.0 * 0.5 * DT + 2.0 * 2.0 * DT)   # + (3 + 1)/2


def test_integrator_limit_clamps_both_ways():
    it = Integrator(DT, gain=1.0, limit=0.05, trapezoidal=False)
    for _ in range(10):
        it.step(1.0)
    assert it.x == 0.05
    for _ in range(20):
        it.step(-1.0)
    assert it.x == -0.05
    it.step(1.0)
    assert it.x == pytest.approx(-0.04)                             # unwinds from the limit
    free = Integrator(DT, gain=1.0, trapezoidal=False)               # no limit
    for _ in range(10):
        free.step(1.0)
    assert free.x == pytest.approx(0.1)


def test_integrator_reset_clears_the_previous_input_and_the_frozen_flag():
    it = Integrator(DT, gain=1.0)
    it.step(1.0)
    it.step(1.0, saturated_sign=+1)
    assert it.frozen
    it.reset(0.25)
    assert (it.x, it.frozen) == (0.25, False)
    assert it.step(1.0) == pytest.approx(0.25 + 0.5 * DT)            # (1 + 0)/2: the old u is gone


def test_integrator_freezes_only_in_the_saturated_direction():
    it = Integrator(DT, gain=1.0, trapezoidal=False)
    it.step(0.0, saturated_sign=+1)          # du = 0 has no direction: not frozen
    assert not it.frozen and it.x == 0.0
    it.step(-1.0, saturated_sign=-1)         # pushes further into the lower limit: frozen
    assert it.frozen and it.x == 0.0
    it.step(1.0, saturated_sign=-1)          # away from it: integrates
    assert not it.frozen and it.x == pytest.approx(DT)
    it.step(0.0, saturated_sign=-1)
    assert not it.frozen


# --------------------------------------------------------------------------- SCAS channels
from tow_autopilot.core.config import AutopilotConfig, AxisScasConfig, RollScasConfig   # noqa: E402
from tow_autopilot.core.scas import AxisScas, RollScas                                   # noqa: E402


def test_roll_scas_is_loop_gain_times_gc1_of_the_error():
    r = RollScasConfig()
    s = RollScas(r, DT)                                  # default: Tustin, no prewarp
    assert (s.e, s.out) == (0.0, 0.0)
    ref = DiscreteTF(*r.gc1(), DT, "tustin")
    got = [s.step(0.02, 0.01 * k) for k in range(5)]
    want = [r.loop_gain() * ref.step(0.02 - 0.01 * k) for k in range(5)]
    assert got == want and s.e == 0.02 - 0.04 and s.out == got[-1]
    # the method and the prewarp frequency reach G_c1
    z = RollScas(r, DT, "zoh")
    assert z.step(0.02, 0.0) != got[0]
    p = RollScas(r, DT, "tustin", prewarp_radps=50.0)
    assert p.step(0.02, 0.0) != got[0]
    s.reset()
    assert (s.e, s.out) == (0.0, 0.0) and s.gc1.x.tolist() == [0.0, 0.0]
    assert s.step(0.0, 0.0) == 0.0
    u = RollScas(RollScasConfig(compensator="unity"), DT)
    assert u.step(0.1, 0.0) == pytest.approx(RollScasConfig(compensator="unity").loop_gain() * 0.1, rel=1e-12)


def test_axis_scas_laws_by_hand():
    c = AxisScasConfig()
    s = AxisScas(c, DT, washout_tau_s=1.0)                # default: Tustin
    assert (s.u, s.e, s.out, s.acc_err, s.washout) == (0.0, 0.0, 0.0, 0.0, False)
    F = DiscreteTF([1.0, c.K2_radps + 1.0], [1.0, c.K2_radps], DT, "tustin")
    it = Integrator(DT, gain=c.integrator_gain())
    for rate, acc, cmd in ((0.1, -9.0, -9.8), (0.05, -9.5, -9.8), (0.0, -9.8, -9.8)):
        u = it.step(cmd - acc)
        e = c.K3 * u - c.K1 * rate
        assert s.step(rate, acc, cmd) == c.forward_scale_rad * F.step(e)
        assert (s.u, s.e, s.acc_err) == (u, e, cmd - acc)
    # defaults of step: N_c = 0, g = 1, no saturation
    a, b = AxisScas(c, DT, 1.0), AxisScas(c, DT, 1.0)
    assert a.step(0.1, 2.0) == b.step(0.1, 2.0, 0.0, 1.0, 0)
    # the method and the prewarp reach the pseudo-attitude block F
    assert AxisScas(c, DT, 1.0, "zoh").step(0.1, 0.0) != AxisScas(c, DT, 1.0).step(0.1, 0.0)
    assert AxisScas(c, DT, 1.0, "tustin", 5.0).step(0.1, 0.0) != AxisScas(c, DT, 1.0).step(0.1, 0.0)
    s.reset()
    assert (s.u, s.e, s.out, s.acc_err) == (0.0, 0.0, 0.0, 0.0)
    assert s.integ.x == 0.0 and s.F.x.tolist() == [0.0]
    assert s.wo_rate.x.tolist() == [0.0] and s.wo_acc.x.tolist() == [0.0]


def test_axis_scas_washout():
    c = AxisScasConfig()
    tau = 0.5
    s = AxisScas(c, DT, washout_tau_s=tau)
    s.set_washout(True, 0.2, -9.8)                       # filters start in steady state
    assert s.washout
    x_rate, x_acc = s.wo_rate.x.copy(), s.wo_acc.x.copy()
    s.set_washout(True, 5.0, 5.0)                        # already on: no new reset
    assert s.wo_rate.x.tolist() == x_rate.tolist() and s.wo_acc.x.tolist() == x_acc.tolist()
    assert s.step(0.2, -9.8) == pytest.approx(0.0, abs=1e-15)    # steady inputs: nothing passes
    assert s.acc_err == pytest.approx(0.0, abs=1e-12)
    # a step of +1 m/s^2 in N_m: the error is minus the washed-out step, decaying with tau
    s.step(0.2, -8.8)
    assert s.acc_err == pytest.approx(-1.0, rel=0.01)
    n = int(round(tau / DT))
    for _ in range(n - 1):
        s.step(0.2, -8.8)
    assert s.acc_err == pytest.approx(-math.exp(-(n - 1) * DT / tau), rel=0.02)   # T s/(T s + 1), T = tau
    s.set_washout(False, 0.0, 0.0)
    assert not s.washout
    s.step(0.2, -8.8, -9.8)
    assert s.acc_err == pytest.approx(-1.0)              # plain error N_c - N_m again
    s.reset()
    s.set_washout(True, 1.0, 0.0)                        # reset at the value: no 1.0 default
    assert s.wo_rate.step(1.0) == pytest.approx(0.0, abs=1e-15)


# --------------------------------------------------------------------------- MA blend, phase-in
from tow_autopilot.core.maneuver import CosineBlend, phase_in      # noqa: E402


def test_cosine_blend_eq21_by_hand():
    b = CosineBlend([0.0, 0.1, -0.2], [0.2, 0.1, 0.2], t_1=2.0, t_M=4.0)
    assert b.t_end == 6.0
    assert b.value(1.0).tolist() == [0.0, 0.1, -0.2] and b.value(7.0).tolist() == pytest.approx([0.2, 0.1, 0.2])
    # half-way: 1/2 (d2 - d1)(1 - cos(pi/2)) + d1
    assert b.value(4.0).tolist() == pytest.approx([0.1, 0.1, 0.0], abs=1e-15)
    assert b.value(3.0)[0] == pytest.approx(0.1 * (1 - math.cos(math.pi / 4)))
    assert not b.done(5.999) and b.done(6.0)
    two = CosineBlend([1.0, 2.0], [3.0, 6.0], 0.0, 1.0)       # any length (the generic path)
    assert two.value3(0.5) == pytest.approx((2.0, 4.0)) and two.value3(0.0) == (1.0, 2.0)


def test_phase_in_cosine_ramp_by_hand():
    assert phase_in(0.5, 1.0, 2.0) == 0.0 and phase_in(-10.0, 1.0, 2.0) == 0.0
    assert phase_in(1.0, 1.0, 2.0) == 0.0
    assert phase_in(2.0, 1.0, 2.0) == pytest.approx(0.5)
    assert phase_in(1.5, 1.0, 2.0) == pytest.approx(0.5 * (1 - math.cos(math.pi / 4)))
    assert phase_in(3.0, 1.0, 2.0) == 1.0 and phase_in(30.0, 1.0, 2.0) == 1.0


# --------------------------------------------------------------------------- SKA
from tow_autopilot.core.config import StationkeepingConfig     # noqa: E402
from tow_autopilot.core.stationkeeping import Stationkeeper, wrap_pi   # noqa: E402


def test_wrap_pi():
    assert wrap_pi(0.5) == 0.5 and wrap_pi(-0.5) == -0.5
    assert wrap_pi(4.0) == pytest.approx(4.0 - 2 * math.pi) and wrap_pi(-4.0) == pytest.approx(2 * math.pi - 4.0)
    assert wrap_pi(1.5 * math.pi) == pytest.approx(-0.5 * math.pi)
    assert wrap_pi(7.0) == pytest.approx(7.0 - 2 * math.pi)


def test_ska_paper_law_by_hand_and_initial_state():
    c = StationkeepingConfig(K_PhiT_rad_per_rad=0.05, K_T_rad_per_N=2e-4)
    s = Stationkeeper(c)
    assert s.correction.tolist() == [0.0, 0.0, 0.0] and (s.e_phi, s.e_T, s.e_T_used) == (0.0, 0.0, 0.0)
    ph, e_phi, e_T = 0.3, 0.1, 50.0
    got = s.corrections(ph, 200.0, ph + e_phi, 250.0)
    assert got[0] == 0.0
    assert got[1] == pytest.approx(0.05 * math.sin(ph) * e_phi - 2e-4 * math.cos(ph) * e_T, rel=1e-12)
    assert got[2] == pytest.approx(-0.05 * math.cos(ph) * e_phi - 2e-4 * math.sin(ph) * e_T, rel=1e-12)
    assert (s.e_phi, s.e_T, s.e_T_used) == pytest.approx((e_phi, e_T, e_T))
    assert s.corrections2(ph, 200.0, ph, None) == (0.0, 0.0)       # no tension target: no e_T
    # azimuth_source = target resolves with Phi_T,target
    t = Stationkeeper(StationkeepingConfig(azimuth_source="target"))
    d_e, d_r = t.corrections2(ph, 250.0, ph + e_phi, 250.0)
    assert d_e == pytest.approx(0.05 * math.sin(ph + e_phi) * e_phi, rel=1e-12)


def test_ska_tension_error_limits_of_half_a_newton():
    c = StationkeepingConfig(tension_error_limit_below_N=0.5, tension_error_limit_above_N=0.25)
    s = Stationkeeper(c)
    s.corrections2(0.0, 100.0, 0.0, 101.0)
    assert s.e_T == 1.0 and s.e_T_used == 0.5
    s.corrections2(0.0, 101.0, 0.0, 100.0)
    assert s.e_T == -1.0 and s.e_T_used == -0.25


def test_ska_pid_terms_by_hand():
    dt = 0.01
    c = StationkeepingConfig(K_PhiT_rad_per_rad=0.0, K_T_rad_per_N=0.0, K_PhiT_i_rad_per_rad_s=2.0,
                             integral_limit_rad=0.1, K_PhiT_d_rad_per_radps=0.3, derivative_filter_s=0.2,
                             derivative_limit_rad=0.02)
    s = Stationkeeper(c, dt)
    # Phi_T = 0 (measured): d_elev = sin 0 u = 0, d_rud = -u_phi
    d_e, d_r = s.corrections2(0.0, 0.0, -0.2, None)               # e = -0.2: integral only
    assert s.i_phi == pytest.approx(2.0 * -0.2 * dt) and d_r == pytest.approx(-s.i_phi)
    d_e, d_r = s.corrections2(0.0, 0.0, -0.1, None)               # de/dt = +10 rad/s
    a = dt / (0.2 + dt)
    assert s.d_phi == pytest.approx(a * 10.0)
    u_d = min(0.02, 0.3 * a * 10.0)                                # 0.143 -> limited to 0.02
    assert d_r == pytest.approx(-(s.i_phi + u_d))
    d_e, d_r = s.corrections2(0.0, 0.0, -0.4, None)               # de/dt = -30 rad/s
    assert s.d_phi < 0 and d_r == pytest.approx(-(s.i_phi - 0.02))
    for _ in range(200):                                           # the integral clamps at -0.1
        s.corrections2(0.0, 0.0, -0.4, None)
    assert s.i_phi == -0.1
    s.reset()
    assert (s.i_phi, s.i_T, s.d_phi) == (0.0, 0.0, 0.0)
    # the default step is the autopilot's 100 Hz
    assert Stationkeeper(c).dt == 0.01


def test_output_without_advancing_for_every_order_and_defaults():
    # order 2 (numpy path) and order 0: output(u) is the next step's y, state untouched
    g2 = DiscreteTF(np.polymul([1 / 0.6, 1], [1 / 5.35, 1]), np.polymul([10.0, 1], [0.01, 1]), DT)
    for _ in range(3):
        g2.step(0.5)
    x = g2.x.copy()
    y = g2.output(-2.0)
    assert g2.x.tolist() == x.tolist()
    assert y == pytest.approx(float(g2.C[0] @ x + g2.D[0, 0] * -2.0), rel=1e-15)
    assert g2.step(-2.0) == y
    g1 = DiscreteTF([1.0, 3.0], [1.0, 2.0], DT)          # order 1 with feed-through D = 1
    g1.step(1.0)
    assert g1.output(2.0) == pytest.approx(g1._c * g1._xs + g1._d * 2.0) and g1._d == pytest.approx(1.0, rel=1e-2)
    assert g1.output(2.0) == g1.step(2.0)
    g0 = DiscreteTF([2.0], [1.0], DT)
    assert g0.output(-3.0) == -6.0 and g0.output(0.5) == 1.0
    # defaults: reset() is the zero steady state, Integrator gain 1 and reset to 0
    g1.reset()
    assert g1.x.tolist() == [0.0] and g1.y == 0.0
    it = Integrator(DT, trapezoidal=False)
    assert it.step(1.0) == pytest.approx(DT)
    it.reset()
    assert it.x == 0.0


def test_axis_scas_discretisation_reaches_the_washout_filters():
    s = AxisScas(AxisScasConfig(), DT, 1.0, "zoh")
    assert s.F.method == s.wo_rate.method == s.wo_acc.method == "zoh"


def test_ska_phase_in_factor_reaches_the_tension_integrator_and_no_derivative_without_gain():
    c = StationkeepingConfig(K_T_i_rad_per_N_s=1e-4, tension_integral_limit_rad=0.1)
    s = Stationkeeper(c)
    s.corrections(0.0, 100.0, 0.0, 150.0, 0.5)           # phasing in: the integrator waits
    assert s.i_T == 0.0
    s.corrections(0.0, 100.0, 0.0, 150.0)                 # default g = 1: it integrates
    assert s.i_T == pytest.approx(1e-4 * 50.0 * 0.01)
    # K_PhiT_d = 0 (the paper's law): the reported azimuth rate stays 0 (status ska_rate_phi_t_radps)
    p = Stationkeeper(StationkeepingConfig())
    p.corrections2(0.0, 0.0, 0.1, None)
    p.corrections2(0.0, 0.0, 0.3, None)
    assert p.d_phi == 0.0

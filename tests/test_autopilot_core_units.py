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

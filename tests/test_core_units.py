"""Unit checks of small tow_sim cores against hand results: the ISA atmosphere and the reel
profiles.  Cheap (no plant runs), so that ``make mutation`` can run them under
NUMBA_DISABLE_JIT=1; written from the mutation survivors (docs/testing.md).
"""
import math
from types import SimpleNamespace as NS

import numpy as np
import pytest

from tow_sim.core.atmosphere import isa
from tow_sim.core.reel import KIND, ReelProfile, reel_eval


# --------------------------------------------------------------------------- ISA
def test_isa_sea_level_and_tropopause_by_hand():
    rho, p, T, a = isa(0.0)
    assert (p, T) == (101325.0, 288.15)
    assert rho == pytest.approx(1.2250, abs=1e-4) and a == pytest.approx(340.294, abs=1e-3)
    rho, p, T, a = isa(11000.0)
    # ICAO standard atmosphere at 11 km: 216.65 K, 22632 Pa, 0.36392 kg/m^3, 295.07 m/s
    assert T == pytest.approx(216.65, abs=1e-9)
    assert p == pytest.approx(22632.06, rel=2e-5) and rho == pytest.approx(0.36392, rel=1e-4)
    assert a == pytest.approx(295.07, abs=0.01)
    rho, p, T, a = isa(1000.0)
    assert rho == pytest.approx(1.1117, abs=1e-4) and T == pytest.approx(281.65, abs=1e-9)


def test_isa_temperature_offset_at_the_standard_pressure():
    rho0, p0, T0, a0 = isa(2000.0)
    rho, p, T, a = isa(2000.0, 15.0)
    assert p == p0 and T == pytest.approx(T0 + 15.0)
    assert rho == pytest.approx(rho0 * T0 / (T0 + 15.0), rel=1e-12)      # p = rho R T
    assert a == pytest.approx(a0 * math.sqrt((T0 + 15.0) / T0), rel=1e-12)
    assert isa(2000.0, -10.0)[2] == pytest.approx(T0 - 10.0)


@pytest.mark.parametrize("h", [-500.0, 0.0, 11000.0])
def test_isa_accepts_its_range_bounds(h):
    assert isa(h)[0] > 0.0


@pytest.mark.parametrize("h", [-500.5, 11000.5, -1e4, 2e4])
def test_isa_rejects_outside_the_troposphere_naming_the_altitude(h):
    with pytest.raises(ValueError, match=rf"^altitude {h} m outside the ISA troposphere model \(-500\.\.11000 m\)$"):
        isa(h)


# --------------------------------------------------------------------------- reel
def _rp(kind, L0=50.0, start=1.0, R=-7.6, t1=2.0, t2=7.0, t3=8.0):
    return np.array([KIND[kind], L0, start, R, t1, t2, t3])


def test_reel_hold_and_before_start():
    assert reel_eval(_rp("hold"), 5.0) == (50.0, 0.0, 0.0)
    for kind in ("constant_rate", "ramp"):
        assert reel_eval(_rp(kind), 0.5) == (50.0, 0.0, 0.0)        # before start_s
        assert reel_eval(_rp(kind), 1.0) == (50.0, 0.0, 0.0)        # at start_s


def test_reel_constant_rate_by_hand():
    rp = _rp("constant_rate", L0=10.0, start=1.0, R=2.0, t3=4.0)
    assert reel_eval(rp, 2.5) == pytest.approx((13.0, 2.0, 0.0))
    assert reel_eval(rp, 5.0) == pytest.approx((18.0, 0.0, 0.0))    # stopped at end_s
    assert reel_eval(rp, 9.0) == pytest.approx((18.0, 0.0, 0.0))


def test_reel_ramp_sec4_profile_by_hand():
    rp = _rp("ramp")
    R = -7.6
    # rate: R/2 (1 - cos(pi tau/t1)), R, R/2 (1 + cos(pi (tau - t2)/(t3 - t2))), 0
    for tau, rate in ((0.5, 0.5 * R * (1 - math.cos(math.pi * 0.25))), (1.0, 0.5 * R), (2.0, R), (4.0, R),
                      (7.0, R), (7.5, 0.5 * R), (8.0, 0.0), (9.0, 0.0)):
        assert reel_eval(rp, 1.0 + tau)[1] == pytest.approx(rate, abs=1e-12), tau
    # lengths: L0 + R (t1/2) at t1, + R (t2 - t1) at t2, + R (t3 - t2)/2 at t3: 6.5 R in all
    assert reel_eval(rp, 3.0)[0] == pytest.approx(50.0 + R * 1.0)
    assert reel_eval(rp, 8.0)[0] == pytest.approx(50.0 + R * 6.0)
    assert reel_eval(rp, 9.0)[0] == pytest.approx(50.0 + R * 6.5) == pytest.approx(0.6)
    assert reel_eval(rp, 20.0) == pytest.approx((0.6, 0.0, 0.0))
    # L, rate and acceleration consistent: central differences of L and of the rate
    h = 1e-5
    for t in (1.3, 2.2, 2.9, 5.0, 8.2, 8.6, 8.95):
        L_m, r_m, _ = reel_eval(rp, t - h)
        L_p, r_p, _ = reel_eval(rp, t + h)
        L, r, a = reel_eval(rp, t)
        assert (L_p - L_m) / (2 * h) == pytest.approx(r, abs=1e-6), t
        assert (r_p - r_m) / (2 * h) == pytest.approx(a, abs=1e-4), t


def test_reel_profile_object_and_length_extrema():
    cfg = NS(profile="ramp", start_s=0.5, rate_max_mps=-7.6, ramp_s=2.0, ramp_down_start_s=7.0, end_s=8.0)
    prof = ReelProfile.from_config(cfg, 50.0)
    assert prof.params.tolist() == [2.0, 50.0, 0.5, -7.6, 2.0, 7.0, 8.0]
    assert prof(0.5 + 8.0) == pytest.approx((0.6, 0.0, 0.0))
    assert prof.length_extrema(20.0) == pytest.approx((0.6, 50.0))
    assert prof.length_extrema(0.2) == (50.0, 50.0)
    out = ReelProfile.from_config(NS(profile="constant_rate", start_s=0.0, rate_max_mps=2.0, ramp_s=0.0,
                                     ramp_down_start_s=0.0, end_s=10.0), 1.0)
    assert out.length_extrema(4.0) == pytest.approx((1.0, 9.0))


def test_reel_ramp_with_a_two_second_ramp_down():
    """t3 - t2 = 2 s (the Sec. IV profile has 1 s, where d and 1/d coincide)."""
    rp = _rp("ramp", L0=10.0, start=0.0, R=2.0, t1=1.0, t2=3.0, t3=5.0)
    # ramp-down rate R/2 (1 + cos(pi (tau - t2)/2)): R/2 half-way
    assert reel_eval(rp, 4.0)[1] == pytest.approx(1.0)
    assert reel_eval(rp, 4.0)[2] == pytest.approx(-0.5 * 2.0 * (math.pi / 2.0))
    # L = L0 + R (t1/2 + (t2 - t1) + (t3 - t2)/2) = 10 + 2 (0.5 + 2 + 1) = 17
    assert reel_eval(rp, 5.0)[0] == pytest.approx(17.0) and reel_eval(rp, 8.0) == pytest.approx((17.0, 0.0, 0.0))


# --------------------------------------------------------------------------- sensors: attitude
def test_sensor_dcm_is_the_rotation_of_the_quaternion():
    """sensors.quat_to_dcm against an independent construction: Rodrigues' formula from the
    quaternion's axis and angle (v_ned = R v_body), for random and non-normalised quaternions."""
    from tow_sim.core.sensors import quat_to_dcm
    rng = np.random.default_rng(15)
    for _ in range(20):
        q = rng.normal(size=4) * rng.uniform(0.2, 5.0)
        u = q / np.linalg.norm(q)
        ang = 2.0 * math.atan2(np.linalg.norm(u[1:]), u[0])
        ax = u[1:] / np.linalg.norm(u[1:])
        K = np.array([[0, -ax[2], ax[1]], [ax[2], 0, -ax[0]], [-ax[1], ax[0], 0]])
        R = np.eye(3) + math.sin(ang) * K + (1 - math.cos(ang)) * K @ K
        assert np.allclose(quat_to_dcm(q), R, atol=1e-12)
    # a 90 deg yaw: body x (forward) points east
    c = math.cos(math.pi / 4)
    assert np.allclose(quat_to_dcm(np.array([c, 0.0, 0.0, c])) @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)

"""The tug wake (dynamics.air_velocity) against an independent Biot-Savart calculation.

The model (docs/physics.md, flow field): two semi-infinite straight vortex filaments from the tug's
wing tips (spacing b' = pi/4 b), trailing behind the tug along its velocity, circulation
Gamma = W/(rho V b'), Lamb-Oseen cores.  Here each filament's induced velocity is integrated
numerically from the Biot-Savart law dv = Gamma/(4 pi) dl x r/|r|^3 (scipy quad along the
filament, no use of the closed form), with the circulation's sense fixed by the physics of a
lifting wing (downwash between the tips, upwash outboard), and compared with the kernel at points
around the wake.  The core factor 1 - exp(-r_perp^2/r_c^2) of the Lamb-Oseen vortex is applied on
the distance from the filament, as in the model.

Hand figures (sea level, the shipped tug: 9000 kg, b = 16 m, 100 m/s): b' = 12.566 m,
Gamma = 9000*9.80665/(1.225*100*12.566) = 57.33 m^2/s; 10 m behind the wing on the centre line
the two tips at 6.283 m each induce Gamma/(2 pi 6.283) * (1 + 10/sqrt(10^2+6.283^2))/2
= 1.452*0.9234 = 1.341 m/s down, 2.68 m/s down in all.
"""
import math

import numpy as np
import pytest
from scipy.integrate import quad

import tow_sim.core.dynamics as dyn
from tow_sim.core.plant import flow_params


def _flowp(gamma, rc, half, wind=(0.0, 0.0, 0.0)):
    p = np.zeros(dyn.NFLOW)
    p[dyn.F_MODEL] = 1.0
    p[dyn.F_WX:dyn.F_WZ + 1] = wind
    p[dyn.F_GAMMA], p[dyn.F_RC], p[dyn.F_HALF] = gamma, rc, half
    return p


def _tug(pos, vel):
    t = np.zeros(31)
    t[0:3], t[3:6] = pos, vel
    return t


def _kernel(flowp, tug, x):
    out = np.zeros(3)
    dyn.air_velocity(flowp, tug, float(x[0]), float(x[1]), float(x[2]), out)
    return out


def _biot_savart(gamma, rc, half, pos, vel, x):
    """Sum over the two tip filaments of Gamma/(4 pi) int dl x (x - s)/|x - s|^3.

    Each filament runs from its tip backward (direction -l, l = flight direction).  Its
    circulation vector follows from Kutta-Joukowski: lift rho V_inf x Gamma_bound is up (-z in
    NED) with the relative wind V_inf = -U l, so the bound vortex points right (+span); the
    horseshoe's right leg carries it aft (vector -Gamma l at the right tip) and the left leg
    brings it forward (+Gamma l at the left tip).  That gives downwash between the tips
    (test_wake_directions_by_hand checks the signs by hand)."""
    pos, vel, x = map(lambda a: np.asarray(a, float), (pos, vel, x))
    l = vel / np.linalg.norm(vel)
    span = np.array([-l[1], l[0], 0.0])
    span /= np.linalg.norm(span)
    v = np.zeros(3)
    for side, sense in ((+1.0, -1.0), (-1.0, +1.0)):     # right tip: -Gamma l, left tip: +Gamma l
        tip = pos + side * half * span
        g = sense * gamma * l                          # circulation vector (the vortex axis)
        d = x - tip
        xi = -d @ l                                    # distance behind the tip
        r_perp = d + xi * l
        rp2 = r_perp @ r_perp
        core = 1.0 - math.exp(-rp2 / rc ** 2)

        def comp(i, s):
            # filament point tip - s l (s >= 0); the vortex element G ds along its axis
            rr = d + s * l
            c = np.cross(g, rr) / (4.0 * math.pi * np.linalg.norm(rr) ** 3)
            return c[i]

        for i in range(3):
            # split at the closest approach (s = xi, if behind the tip) for quad's accuracy
            pts = [0.0] + ([xi] if xi > 0 else []) + [max(xi, 0.0) + 2000.0]
            val = sum(quad(lambda s: comp(i, s), a, b, limit=200, epsabs=1e-12, epsrel=1e-10)[0]
                      for a, b in zip(pts[:-1], pts[1:]))
            # the tail s > S with s = 1/u: a smooth integrand on (0, 1/S]
            val += quad(lambda u: comp(i, 1.0 / u) / u ** 2 if u > 0 else 0.0, 0.0, 1.0 / pts[-1],
                        limit=200, epsabs=1e-14)[0]
            v[i] += core * val
    return v


GAMMA, RC, HALF = 57.33, 0.5, 6.2832


@pytest.mark.parametrize("vel", [(100.0, 0.0, 0.0), (70.0, -70.0, 0.0), (99.0, 5.0, -8.0)])
@pytest.mark.parametrize("x", [
    (-10.0, 0.0, 0.0),        # on the centre line, 10 m behind: downwash
    (-40.0, 0.0, 3.0),        # below the centre line
    (-20.0, 9.0, 0.0),        # outboard of the right tip: upwash
    (-20.0, -9.0, 1.0),       # outboard of the left tip: upwash
    (-15.0, 6.2832, -0.8),    # just above the right tip vortex, inside the core radius scale
    (-15.0, 6.2832, 2.0),     # below the right tip vortex
    (5.0, 3.0, 1.0),          # ahead of the tips (semi-infinite: weak, not zero)
])
def test_wake_kernel_matches_numerical_biot_savart(vel, x):
    pos = np.array([100.0, -30.0, -1000.0])
    vel = np.asarray(vel, float)
    # the points are given in the tug's wings-level frame (x along the track, y right, z down)
    l = vel / np.linalg.norm(vel)
    span = np.array([-l[1], l[0], 0.0]) / np.linalg.norm(l[:2])
    down = np.cross(l, span)
    p = pos + x[0] * l + x[1] * span + x[2] * down
    k = _kernel(_flowp(GAMMA, RC, HALF), _tug(pos, vel), p)
    ref = _biot_savart(GAMMA, RC, HALF, pos, vel, p)
    assert np.allclose(k, ref, rtol=1e-6, atol=1e-8), (k, ref)


def test_wake_directions_by_hand():
    """Downwash between the tips, upwash outboard, rotation about the right tip: inboard on top
    (NED, level flight north); the 2.68 m/s figure of the module docstring."""
    fp, tug = _flowp(GAMMA, RC, HALF), _tug((0.0, 0.0, -1000.0), (100.0, 0.0, 0.0))
    c = _kernel(fp, tug, (-10.0, 0.0, -1000.0))
    hand = 2.0 * GAMMA / (2.0 * math.pi * HALF) * 0.5 * (1.0 + 10.0 / math.hypot(10.0, HALF))
    assert hand == pytest.approx(2.68, abs=0.005)
    assert c[2] == pytest.approx(hand, rel=1e-6) and abs(c[0]) < 1e-12 and abs(c[1]) < 1e-12
    out = _kernel(fp, tug, (-300.0, HALF + 3.0, -1000.0))
    assert out[2] < -0.5                                   # upwash outboard of the right tip
    top = _kernel(fp, tug, (-300.0, HALF, -1003.0))        # 3 m above the right vortex
    bot = _kernel(fp, tug, (-300.0, HALF, -997.0))
    assert top[1] < -0.5 and bot[1] > 0.5                  # inboard on top, outboard below
    far = _kernel(fp, tug, (-300.0, 0.0, -1000.0))         # far downstream: 2D pair value
    assert far[2] == pytest.approx(GAMMA / (math.pi * HALF), rel=1e-3)


def test_wake_wind_superposed_and_core_regular():
    fp = _flowp(GAMMA, RC, HALF, wind=(1.0, -2.0, 0.5))
    tug = _tug((0.0, 0.0, 0.0), (100.0, 0.0, 0.0))
    a = _kernel(fp, tug, (-50.0, 2.0, 1.0))
    b = _kernel(_flowp(GAMMA, RC, HALF), tug, (-50.0, 2.0, 1.0))
    assert np.allclose(a - b, (1.0, -2.0, 0.5), atol=1e-12)
    # on the right filament's axis its own field vanishes (solid-body core): only the left
    # vortex, 2 h away, induces downwash; near the axis the Lamb-Oseen peak bounds the speed
    on = _kernel(_flowp(GAMMA, RC, HALF), tug, (-50.0, HALF, 0.0))
    left = GAMMA / (2 * math.pi * 2 * HALF) * 0.5 * (1 + 50.0 / math.hypot(50.0, 2 * HALF))
    assert on == pytest.approx([0.0, 0.0, left], rel=1e-6, abs=1e-12)
    peak = GAMMA / (2 * math.pi * RC) * 0.6382      # max of (1 - exp(-x^2))/x at x = 1.1209
    for dz in np.linspace(-2.0, 2.0, 41):
        w = _kernel(_flowp(GAMMA, RC, HALF), tug, (-400.0, HALF, dz))
        assert np.linalg.norm(w) < peak + GAMMA / (2 * math.pi * (2 * HALF - 2.0)) + 1e-9


def test_flow_params_circulation_is_weight_over_rho_v_bprime():
    from types import SimpleNamespace as NS
    f = NS(model="wake", wind_ned_mps=(0.0, 0.0, 0.0), wake_span_factor=math.pi / 4.0, wake_core_radius_m=0.5)
    tug = NS(mass_kg=9000.0, wingspan_m=16.0, speed_mps=100.0)
    p = flow_params(f, tug, rho=1.225, g=9.80665)
    bp = math.pi / 4.0 * 16.0
    assert p[dyn.F_GAMMA] == pytest.approx(9000.0 * 9.80665 / (1.225 * 100.0 * bp), rel=1e-12)
    assert p[dyn.F_GAMMA] == pytest.approx(57.33, abs=0.01)
    assert p[dyn.F_HALF] == pytest.approx(bp / 2.0) and p[dyn.F_RC] == 0.5

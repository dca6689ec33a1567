"""The linear closed-loop simulator of the autopilot tests (tow_autopilot.core.linsim) against
the continuous models it discretises (issue 15, mutation testing): a surface command held over
each control period (ZOH) gives the continuous response at the sample times exactly, so with a
stand-in autopilot that holds fixed deflections every output must be the continuous step
response of actuator x vehicle (x accelerometer lag) at t_k, computed here from the polynomials
with scipy.signal.lsim (an independent path: no python-control, no cont2discrete); the roll
moment L_ext enters through 1 / (I_x (s^2 + b s)) (p' = L / I_x - b p), in closed form; the
Measurements handed to the autopilot carry the model's outputs in the documented fields.
< 2 s of CPU."""
import math
from types import SimpleNamespace

import control as ct
import numpy as np
import pytest
from scipy.signal import lsim

from tow_autopilot.core import design
from tow_autopilot.core import linsim as LS
from tow_autopilot.core.config import AutopilotConfig

# distinct pitch and yaw models (the default yaw mirrors pitch)
TFS = {"q_de": ([146.12, 596.17], [1.0, 8.03, 291.29]),
       "nz_de": ([-36.3, -169.0, -58363.0], [1.0, 8.03, 291.29]),
       "phi_da": ([600.0], [2.0, 8.0, 0.0]),          # 300 / (s^2 + 4 s), not monic
       "r_dr": ([-80.0, -150.0], [1.0, 5.0, 150.0]),
       "ny_dr": ([20.0, 90.0, 21000.0], [1.0, 5.0, 150.0])}
IX = design.TABLE1["Ix_kgm2"]


class HoldAutopilot:
    """Stand-in for the Autopilot: fixed deflections, records what it is given."""

    def __init__(self, da, de, dr):
        self.sc = SimpleNamespace(aileron=da, elevator=de, rudder=dr)
        self.calls = []

    def step(self, t, meas, cmd):
        self.calls.append((t, meas, cmd))
        return self.sc


def _act(cfg, eps=0.0):
    w = 2 * math.pi * cfg.design.actuator_hz
    z = cfg.design.actuator_zeta
    num = np.polyadd([w * w], np.multiply(eps, [1.0, 2 * z * w, w * w]))      # Eq. (14): act + eps
    return num, [1.0, 2 * z * w, w * w]


def _resp(num, den, t, u=1.0):
    """Continuous response of num/den to a constant input u from rest at the times t."""
    _, y, _ = lsim((num, den), np.full(t.shape, u), t)
    return y


def _series(*tfs):
    num, den = [1.0], [1.0]
    for n, d in tfs:
        num, den = np.polymul(num, n), np.polymul(den, d)
    return num, den


@pytest.mark.parametrize("eps", [0.0, 0.05])
def test_held_surfaces_give_the_continuous_responses_at_the_samples(eps):
    cfg = AutopilotConfig()
    ap = HoldAutopilot(0.01, -0.02, 0.015)
    r = LS.simulate(cfg, 0.5, lambda t: ("cmd", t), tfs=TFS, epsilon=eps, autopilot=ap)
    dt = 1.0 / cfg.rate_hz
    n = int(round(0.5 / dt)) + 1
    t = np.arange(n) * dt
    assert r["t"] == pytest.approx(t, rel=0, abs=1e-15) and r["autopilot"] is ap
    acc = ([cfg.design.accelerometer_lag_radps], [1.0, cfg.design.accelerometer_lag_radps])
    act = _act(cfg)
    want = {"phi": 0.01 * _resp(*_series(_act(cfg, eps), TFS["phi_da"]), t),
            "q": -0.02 * _resp(*_series(act, TFS["q_de"]), t),
            "nz": -0.02 * _resp(*_series(act, TFS["nz_de"], acc), t),
            "r": 0.015 * _resp(*_series(act, TFS["r_dr"]), t),
            "ny": 0.015 * _resp(*_series(act, TFS["ny_dr"], acc), t)}
    for key, y in want.items():
        scale = np.abs(y).max()
        assert scale > 1e-4, key
        assert r[key] == pytest.approx(y, rel=0, abs=1e-7 * scale), key
    assert (r["da"] == 0.01).all() and (r["de"] == -0.02).all() and (r["dr"] == 0.015).all()
    # what the autopilot was given at each tick: the outputs in the Measurements' fields
    assert len(ap.calls) == n
    for k, (tk, m, cmd) in enumerate(ap.calls):
        assert tk == k * dt and m.t == tk and cmd == ("cmd", tk)
        assert (m.p, m.fx, m.theta) == (0.0, 0.0, 0.0)
        assert (m.q, m.fz, m.r, m.fy, m.phi) == (r["q"][k], r["nz"][k], r["r"][k], r["ny"][k], r["phi"][k])


def test_roll_moment_and_vertical_gyro_offset():
    """L_ext with the surfaces at 0: phi = L / (I_x b) (t - (1 - e^{-b t}) / b) with b = 5.35 /s
    (the roll damping of phi/da = 498.42 / (s^2 + 5.35 s)); the gyro offset n reaches the
    autopilot as n K_VG / K'_VG = n / K_VG_factor added to phi."""
    cfg = AutopilotConfig()
    ap = HoldAutopilot(0.0, 0.0, 0.0)
    L, n_off = 2.5, math.radians(1.0)
    r = LS.simulate(cfg, 1.0, lambda t: None, L_ext_Nm=L, gyro_offset_rad=n_off, autopilot=ap)
    t, b = r["t"], 5.35
    want = L / (IX * b) * (t - (1 - np.exp(-b * t)) / b)
    assert r["phi"] == pytest.approx(want, rel=1e-6, abs=1e-12)
    for k, (_t, m, cmd) in enumerate(ap.calls):
        assert cmd is None
        assert m.phi == pytest.approx(r["phi"][k] + n_off / cfg.roll.K_VG_factor, rel=1e-14, abs=1e-16)
    assert not r["q"].any() and not r["r"].any() and not r["nz"].any() and not r["ny"].any()


def test_stacked_mimo_is_each_block_and_discretisation_is_zoh():
    blocks = [[ct.tf([2.0], [1.0, 3.0]), ct.tf([1.0, 0.5], [1.0, 0.2])],
              [ct.tf([1.0], [1.0, 1.0, 4.0]), ct.tf([0.0], [1.0])]]
    A, B, C, D = LS._stack(blocks)
    assert A.shape == (4, 4) and B.shape == (4, 2) and C.shape == (2, 4) and D.shape == (2, 2)
    for s in (0.3j, 1.0 + 2.0j, 7.0j):
        G = C @ np.linalg.solve(s * np.eye(4) - A, B) + D
        for i in range(2):
            for j in range(2):
                num, den = blocks[i][j].num[0][0], blocks[i][j].den[0][0]
                assert G[i, j] == pytest.approx(np.polyval(num, s) / np.polyval(den, s), rel=1e-12, abs=1e-14), (i, j, s)
    assert D.tolist() == [[0.0, 1.0], [0.0, 0.0]]
    # ZOH: a first-order block 2 / (s + 3) under a held unit input: y_k = (2/3)(1 - e^{-3 k dt})
    sysd = LS._DSys([[blocks[0][0]]], 0.05)
    ys = []
    for _k in range(20):
        ys.append(float(sysd.output(1.0)[0]))
        sysd.advance(1.0)
    k = np.arange(20)
    assert ys == pytest.approx(2 / 3 * (1 - np.exp(-3 * 0.05 * k)), rel=1e-12, abs=1e-15)
    # a direct feedthrough is in the output at once
    sysd = LS._DSys([[blocks[0][1]]], 0.05)
    assert float(sysd.output(2.0)[0]) == pytest.approx(2.0) and sysd.x.tolist() == [0.0]


def test_roll_and_axis_plants_are_the_documented_products():
    cfg = AutopilotConfig()
    roll = LS.roll_plant(cfg, TFS["phi_da"], epsilon=0.1)
    axis = LS.axis_plant(cfg, TFS["r_dr"], TFS["ny_dr"])
    act, acc = _act(cfg), ([cfg.design.accelerometer_lag_radps], [1.0, cfg.design.accelerometer_lag_radps])
    # the moment channel: phi/da / (a I_x) with a = 300 (the gain of 300 / (s^2 + 4 s)) = 1 / (I_x (s^2 + 4 s))
    want_roll = [_series(_act(cfg, 0.1), TFS["phi_da"]), ([1.0 / IX], [1.0, 4.0, 0.0])]
    want_axis = [_series(act, TFS["r_dr"]), _series(act, TFS["ny_dr"], acc)]
    for got, (num, den) in zip([roll[0][0], roll[0][1], axis[0][0], axis[1][0]], want_roll + want_axis):
        for s in (0.5j, 3.0 + 1.0j, 40.0j):
            g = np.polyval(got.num[0][0], s) / np.polyval(got.den[0][0], s)
            assert g == pytest.approx(np.polyval(num, s) / np.polyval(den, s), rel=1e-9)
    assert len(roll) == 1 and len(roll[0]) == 2 and len(axis) == 2 and len(axis[0]) == 1
    # the default roll plant is the paper's phi/da = 498.42 / (s^2 + 5.35 s), without feed-through
    d0, d1 = LS.roll_plant(cfg)[0]
    for s_ in (2j, 0.3 + 9j):
        g0 = np.polyval(d0.num[0][0], s_) / np.polyval(d0.den[0][0], s_)
        num, den = _series(act, ([498.42], [1.0, 5.35, 0.0]))
        assert g0 == pytest.approx(np.polyval(num, s_) / np.polyval(den, s_), rel=1e-9)
        g1 = np.polyval(d1.num[0][0], s_) / np.polyval(d1.den[0][0], s_)
        assert g1 == pytest.approx(1 / (IX * (s_ ** 2 + 5.35 * s_)), rel=1e-9)

"""Discrete (100 Hz) implementation of every continuous block vs the continuous one: within 2 %."""
import math

import control as ct
import numpy as np
import pytest

from tow_autopilot.core import design
from tow_autopilot.core.config import AutopilotConfig
from tow_autopilot.core.discrete import DiscreteTF, Integrator
from tow_autopilot.core.linsim import simulate
from tow_runtime.types import AutopilotCommand

DT = 0.01


SKIP = 5   # samples: G_c1 lead pole at 100 rad/s has a one-sample time constant at 100 Hz; 5 time constants


def _cmp(num, den, t_end, method="tustin", prewarp=None):
    n = int(round(t_end / DT)) + 1
    t = np.arange(n) * DT
    yd = DiscreteTF(num, den, DT, method, prewarp).simulate(np.ones(n))
    yc = np.asarray(ct.step_response(ct.tf(num, den), t).outputs).squeeze()
    scale = max(np.max(np.abs(yc)), 1e-12)
    return np.max(np.abs(yd - yc)[SKIP:]) / scale


def test_blocks_step_within_2pct():
    c = AutopilotConfig()
    blocks = {
        "G_c1": (c.roll.gc1(), 60.0),
        "pseudo-attitude F": (([1.0, c.pitch.K2_radps + 1.0], [1.0, c.pitch.K2_radps]), 20.0),
        "washout": (([c.washout_tau_s, 0.0], [c.washout_tau_s, 1.0]), 5.0),
        "accelerometer": (([188.4], [1.0, 188.4]), 0.2),
    }
    for name, ((num, den), T) in blocks.items():
        for method in ("tustin", "zoh"):
            err = _cmp(num, den, T, method)
            print(f"{name:18s} {method}: max step error from sample {SKIP} on {100 * err:.3f} %")
            assert err < 0.02, (name, method)


def test_prewarp_matches_at_frequency():
    w0 = 30.0
    num, den = [1.0], [1.0 / w0, 1.0]
    d = DiscreteTF(num, den, DT, "tustin", prewarp_radps=w0)
    z = np.exp(1j * w0 * DT)
    A, B, C, D = d.A, d.B, d.C, d.D
    Hd = (C @ np.linalg.solve(z * np.eye(A.shape[0]) - A, B) + D)[0, 0]
    assert abs(Hd - 1.0 / (1j + 1.0)) < 1e-9
    plain = DiscreteTF(num, den, DT, "tustin")
    Hp = (plain.C @ np.linalg.solve(z * np.eye(1) - plain.A, plain.B) + plain.D)[0, 0]
    assert abs(Hp - 1.0 / (1j + 1.0)) > 1e-4          # the prewarp really changes something


def test_integrator_antiwindup_clamps():
    it = Integrator(DT, gain=1.0)
    for _ in range(100):
        it.step(1.0)
    x = it.x
    assert x == pytest.approx(1.0 - 0.5 * DT, rel=1e-6)   # trapezoidal, first step half
    for _ in range(100):
        it.step(1.0, saturated_sign=+1)
    assert it.x == x and it.frozen
    it.step(-1.0, saturated_sign=+1)                      # unwinding is allowed
    it.step(-1.0, saturated_sign=+1)
    assert it.x < x


def test_closed_loop_discrete_vs_continuous_within_2pct():
    """The continuous loop model carries the hold's T/2 delay at the actuator input, so a step
    command reaches its actuator T/2 late; in the sampled loop a step aligned with a sample is
    held, not delayed.  Compare with the continuous response advanced by T/2."""
    c = AutopilotConfig()
    loops = design.all_loops(c)["_closed"]
    tf = np.arange(0.0, 10.02, 0.0005)
    for axis, kw, key, amp in (("pitch", "nz_cmd_mps2", "nz", -9.8), ("yaw", "ny_cmd_mps2", "ny", 9.8),
                               ("roll", "phi_cmd_rad", "phi", math.radians(5.0))):
        r = simulate(c, 10.0, lambda t: AutopilotCommand(mode="scas", **{kw: amp}))
        yf = np.asarray(ct.step_response(loops[axis], tf).outputs).squeeze() * amp
        yc = np.interp(r["t"] + 0.5 * DT, tf, yf)
        err = np.max(np.abs(r[key] - yc)) / abs(amp)
        print(f"{axis}: discrete vs continuous closed loop, max error {100 * err:.3f} % of the step")
        assert err < 0.02


def test_tf2ss_and_cont2discrete_are_scipy_signals_bit_for_bit():
    """discrete.py writes out scipy.signal's tf2ss/cont2discrete (scipy.signal cost 1.5-1.9 s of
    every process start): the same matrices, bit for bit, on random SISO blocks of order 0-4."""
    import numpy as np
    from scipy import signal

    from tow_autopilot.core import discrete as Dm

    rng = np.random.default_rng(1)
    cases = [([1.0], [1.0]), ([2.0], [1.0, 3.0]), ([1.0, 0.0], [1.0, 1.0]), ([0.0, 0.0, 5.0], [2.0, 3.0, 4.0]),
             ([0.0, 1.0], [0.0, 2.0, 1.0])]
    for _ in range(100):
        K = int(rng.integers(1, 6))
        M = int(rng.integers(1, K + 1))
        cases.append((list(rng.normal(size=M)), [abs(rng.normal()) + 0.1] + list(rng.normal(size=K - 1))))
    for num, den in cases:
        a, b = signal.tf2ss(num, den), Dm.tf2ss(num, den)
        assert all(x.shape == y.shape and np.array_equal(x, y) for x, y in zip(a, b)), (num, den)
        if a[0].size == 0:
            continue
        for m in ("zoh", "bilinear"):
            A, B = signal.cont2discrete(a, 0.01, method=m), Dm.cont2discrete(b, 0.01, method=m)
            assert all(np.array_equal(x, y) for x, y in zip(A[:4], B[:4])), (num, den, m)
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-c", "import sys, tow_sim.closedloop, tow_autopilot.core.autopilot; "
                        "print('scipy.signal' in sys.modules)"], capture_output=True, text=True)
    assert r.stdout.strip() == "False", r.stderr

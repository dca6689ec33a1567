"""Fig. 7: normal-acceleration step on the linear short-period model."""
import math

import numpy as np
import pytest

from tow_autopilot.core import design
from tow_autopilot.core.config import AutopilotConfig
from tow_autopilot.core.linsim import simulate
from tow_runtime.types import AutopilotCommand

# Bounds of the Fig. 7 step response derived from Table 3 (the paper gives no figures of Fig. 7:
# "no requirements were set on the time constant and the bandwidth").  Table 3's outer loop has
# GM 25 dB; a tolerance of +-3 dB on it (that of test_autopilot_margins.py) allows the outer-loop
# gain k_o = K_z K_ACC between 0.56x and 1.12x of the shipped value (the shipped loop gives
# 23.0 dB, so 22 dB is 1.12x and 28 dB 0.56x).  Over that band the reconstructed loop (design.py,
# paper plant Eqs. (18)) gives rise 10-90 % 0.80-1.37 s, 2 % settling 3.8-8.0 s, overshoot
# 18.0-18.5 % (computed once with K_acc scaled by 0.564 / 1.125; the shipped gains give 0.88 s,
# 4.06 s, 18.2 %).  The bounds below add 5 % on each side.  A doubled k_o gives 0.48 s / 2.8 s and
# fails; half of it gives 1.50 s / 8.6 s and fails.  The overshoot bound is loose (PM 60 +- 10 deg
# of Table 3 does not pin it in a loop that is not second order): it catches a lost damping or a
# first-order (no overshoot) response.
RISE_S = (0.75, 1.45)
SETTLING_S = (3.6, 8.4)
OVERSHOOT_PCT = (5.0, 30.0)


def test_outer_loop_gain_is_table3():
    """k_o = K_z K_ACC: Table 3 K_z = -0.1 (yaw K_y = +0.1) times Eq. (19) K_ACC = 1/9.8 V s^2/m."""
    c = AutopilotConfig()
    assert c.pitch.integrator_gain() == pytest.approx(-0.1 / 9.8, rel=1e-12)
    assert c.yaw.integrator_gain() == pytest.approx(+0.1 / 9.8, rel=1e-12)


def test_nz_step_continuous_zero_error_and_times():
    T = design.all_loops(AutopilotConfig())["_closed"]["pitch"]
    m = design.step_metrics(T, 20.0)
    print(f"Fig. 7 (continuous): rise 10-90 % {m['rise_s']:.3f} s, 2 % settling {m['settling_2pct_s']:.3f} s, "
          f"overshoot {m['overshoot_pct']:.1f} %")
    # dcgain is 1 for any loop with an integrator, stable or not: stability first, then the
    # simulated end value (integral action: zero steady-state error)
    assert np.all(np.real(T.poles()) < 0)
    assert abs(m["y_end"] - 1.0) < 1e-3
    assert RISE_S[0] < m["rise_s"] < RISE_S[1]
    assert SETTLING_S[0] < m["settling_2pct_s"] < SETTLING_S[1]
    assert OVERSHOOT_PCT[0] < m["overshoot_pct"] < OVERSHOOT_PCT[1]


@pytest.mark.parametrize("axis,cmd,key", [("pitch", "nz_cmd_mps2", "nz"), ("yaw", "ny_cmd_mps2", "ny")])
def test_accel_step_discrete_autopilot(axis, cmd, key):
    c = AutopilotConfig()
    N = -9.8 if axis == "pitch" else 9.8     # 1 g pull-up (N_z < 0), 1 g to the right
    r = simulate(c, 15.0, lambda t: AutopilotCommand(mode="scas", **{cmd: N}))
    y = r[key]
    t = r["t"]
    i10, i90 = np.argmax(y / N >= 0.1), np.argmax(y / N >= 0.9)
    out = np.nonzero(np.abs(y - N) > 0.02 * abs(N))[0]
    ts = t[out[-1] + 1]
    over = 100.0 * (np.max(y / N) - 1.0)
    print(f"{axis}: final {y[-1]:.4f} m/s^2, rise {t[i90] - t[i10]:.3f} s, 2 % settling {ts:.3f} s, overshoot {over:.1f} %")
    assert y[-1] == pytest.approx(N, rel=0.005)
    # the discrete autopilot on the same linear model: the continuous loop's Table 3 bounds
    assert RISE_S[0] < t[i90] - t[i10] < RISE_S[1]
    assert SETTLING_S[0] < ts < SETTLING_S[1]
    assert OVERSHOOT_PCT[0] < over < OVERSHOOT_PCT[1]
    # the free vehicle pulls up: + elevator (nose up) for N_z < 0; + rudder for N_y > 0
    assert np.sign(r["de" if axis == "pitch" else "dr"][-1]) == 1

"""Tow-cable reel: prescribed deployed length L(t) with analytic rate and acceleration.

Profiles (times relative to ``start_s``; R = ``rate_max_mps``, + pays out, - reels in):
  hold           L = L0
  constant_rate  dL/dt = R on [0, end_s]
  ramp           the Sec. IV profile: dL/dt = R/2 (1 - cos(pi tau / t1)) on [0, t1], R on
                 [t1, t2], R/2 (1 + cos(pi (tau - t2) / (t3 - t2))) on [t2, t3], 0 after.
                 Reeled length = R (t1/2 + (t2 - t1) + (t3 - t2)/2); with t1 = 2, t2 = 7,
                 t3 = 8 s that is 6.5 R, so 50 m -> 0.6 m needs R = -7.6 m/s (NOTES.md).
The printed ramp-down formula of the paper reuses t1 and does not reach zero at 8 s; the text
("retrieval from 50 m to 0.6 m took 8 s", "the retrieval rate became 0") fixes the intent.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

KIND = {"hold": 0.0, "constant_rate": 1.0, "ramp": 2.0}


@njit(cache=True)
def reel_eval(rp, t):
    """(L, dL/dt, d2L/dt2) for the parameter vector rp = [kind, L0, t_start, R, t1, t2, t3]."""
    kind = rp[0]
    L0 = rp[1]
    tau = t - rp[2]
    R = rp[3]
    if kind == 0.0 or tau <= 0.0:
        return L0, 0.0, 0.0
    if kind == 1.0:
        t3 = rp[6]
        if tau >= t3:
            return L0 + R * t3, 0.0, 0.0
        return L0 + R * tau, R, 0.0
    t1 = rp[4]
    t2 = rp[5]
    t3 = rp[6]
    if tau <= t1:
        w = math.pi / t1
        return (L0 + 0.5 * R * (tau - math.sin(w * tau) / w), 0.5 * R * (1.0 - math.cos(w * tau)),
                0.5 * R * w * math.sin(w * tau))
    L1 = L0 + 0.5 * R * t1
    if tau <= t2:
        return L1 + R * (tau - t1), R, 0.0
    L2 = L1 + R * (t2 - t1)
    d = t3 - t2
    w = math.pi / d
    if tau <= t3:
        s = tau - t2
        return (L2 + 0.5 * R * (s + math.sin(w * s) / w), 0.5 * R * (1.0 + math.cos(w * s)),
                -0.5 * R * w * math.sin(w * s))
    return L2 + 0.5 * R * d, 0.0, 0.0


class ReelProfile:
    def __init__(self, params: np.ndarray):
        self.params = np.asarray(params, dtype=np.float64)

    @classmethod
    def from_config(cls, cfg, initial_length_m: float) -> "ReelProfile":
        return cls(np.array([KIND[cfg.profile], float(initial_length_m), cfg.start_s, cfg.rate_max_mps,
                             cfg.ramp_s, cfg.ramp_down_start_s, cfg.end_s]))

    def __call__(self, t: float) -> tuple[float, float, float]:
        return reel_eval(self.params, float(t))

    def length_extrema(self, duration_s: float) -> tuple[float, float]:
        """Min and max deployed length over [0, duration] (the profile is monotone).

        Uses the plain-Python body of the kernel: config validation must not pay numba's
        dispatch/cache-load cost in every process that loads a scenario."""
        f = getattr(reel_eval, "py_func", reel_eval)   # plain Python under NUMBA_DISABLE_JIT=1
        vals = [f(self.params, 0.0)[0], f(self.params, float(duration_s))[0]]
        return min(vals), max(vals)

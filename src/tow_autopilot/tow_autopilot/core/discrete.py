"""Continuous transfer functions -> discrete state space, stepped one sample at a time.

* ``tustin`` (bilinear) with optional prewarping at a chosen frequency (the block's corner) so
  that the discrete block matches the continuous one exactly there; ``zoh`` for blocks whose
  input really is held (sensor lags).
* :class:`Integrator` with clamping anti-windup: the state is not advanced when the loop's
  output is saturated and the increment would drive it further into saturation.
No rclpy; numpy/scipy only.

The conversions ``tf2ss`` and ``cont2discrete`` are those of ``scipy.signal`` written out here
(the same numpy/scipy.linalg operations in the same order, so the matrices are bit-identical,
tests/test_autopilot_discrete.py): importing scipy.signal took 1.5-1.9 s of every process start
(``tow-sil run``, each SIL node), scipy.linalg 0.3 s.
"""
from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np


def _normalize(num: Sequence[float], den: Sequence[float]):
    num = np.atleast_1d(np.asarray(num, dtype=float))
    den = np.atleast_1d(np.asarray(den, dtype=float))
    num = np.trim_zeros(num, "f") if np.any(num) else np.array([0.0])
    den = np.trim_zeros(den, "f")
    if len(num) > len(den):
        raise ValueError("improper transfer function (numerator degree > denominator degree)")
    return num / den[0], den / den[0]


def tf2ss(num, den):
    """= ``scipy.signal.tf2ss`` for a SISO transfer function (controller canonical form)."""
    num = np.atleast_1d(np.asarray(num, dtype=float))
    den = np.atleast_1d(np.asarray(den, dtype=float))
    # scipy.signal.normalize: trim the denominator's leading zeros, divide by den[0], drop the
    # numerator's leading coefficients of magnitude <= 1e-14 (at least one stays)
    nz = np.nonzero(den)[0]
    if not nz.size:
        raise ValueError("Denominator must have at least on nonzero element.")
    den = den[nz[0]:]
    num, den = num / den[0], den / den[0]
    lead = 0
    for x in num:
        if abs(x) <= 1e-14:
            lead += 1
        else:
            break
    if lead == num.size:
        lead -= 1
    num = np.asarray([num[lead:]], num.dtype)
    M = num.shape[1]
    K = len(den)
    if M > K:
        raise ValueError("Improper transfer function. `num` is longer than `den`.")
    if M == 0 or K == 0:
        return (np.array([], float), np.array([], float), np.array([], float), np.array([], float))
    num = np.hstack((np.zeros((num.shape[0], K - M), dtype=num.dtype), num))
    D = np.atleast_2d(num[:, 0]) if num.shape[-1] > 0 else np.array([[0]], float)
    if K == 1:
        D = D.reshape(num.shape)
        return (np.zeros((1, 1)), np.zeros((1, D.shape[1])), np.zeros((D.shape[0], 1)), D)
    frow = -np.array([den[1:]])
    A = np.r_[frow, np.eye(K - 2, K - 1)]
    B = np.eye(K - 1, 1)
    C = num[:, 1:] - np.outer(num[:, 0], den[1:])
    D = D.reshape((C.shape[0], B.shape[1]))
    return A, B, C, D


def cont2discrete(system, dt: float, method: str = "zoh"):
    """= ``scipy.signal.cont2discrete`` for a state space (a, b, c, d) and method zoh or bilinear."""
    from scipy import linalg

    a, b, c, d = system
    if method == "bilinear":
        alpha = 0.5
        ima = np.eye(a.shape[0]) - alpha * dt * a
        ad = linalg.solve(ima, np.eye(a.shape[0]) + (1.0 - alpha) * dt * a)
        bd = linalg.solve(ima, dt * b)
        cd = linalg.solve(ima.transpose(), c.transpose())
        cd = cd.transpose()
        dd = d + alpha * np.dot(c, bd)
    elif method == "zoh":
        em_upper = np.hstack((a, b))
        em_lower = np.hstack((np.zeros((b.shape[1], a.shape[0])), np.zeros((b.shape[1], b.shape[1]))))
        em = np.vstack((em_upper, em_lower))
        ms = linalg.expm(dt * em)
        ms = ms[:a.shape[0], :]
        ad = ms[:, 0:a.shape[1]]
        bd = ms[:, a.shape[1]:]
        cd = c
        dd = d
    else:
        raise ValueError(f"Unknown transformation method '{method}'")
    return ad, bd, cd, dd, dt


def c2d(num, den, dt: float, method: str = "tustin", prewarp_radps: Optional[float] = None):
    """Discretise ``num/den`` (descending powers of s).  Returns (A, B, C, D) of the discrete
    state space x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k]."""
    num, den = _normalize(num, den)
    if len(den) == 1:
        # a static gain: no state (scipy's tf2ss would give a dummy 1x1 state, which the
        # bilinear map turns into a pole at z = 1)
        return (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[float(num[0])]]))
    A, B, C, D = tf2ss(num, den)
    if method == "zoh":
        Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, D), dt, method="zoh")
    elif method == "tustin":
        if prewarp_radps:
            # prewarping: s = w/tan(w dt/2) (z-1)/(z+1), i.e. plain bilinear applied to G(k s)
            # with k = w / (2/dt tan(w dt/2)); G(k s) has the state space (A/k, B/k, C, D)
            w = float(prewarp_radps)
            if w * dt / 2.0 >= math.pi / 2.0:
                raise ValueError(f"prewarp frequency {w} rad/s above Nyquist for dt={dt}")
            k = w / (2.0 / dt * math.tan(w * dt / 2.0))
            Ad, Bd, Cd, Dd, _ = cont2discrete((A / k, B / k, C, D), dt, method="bilinear")
        else:
            Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, D), dt, method="bilinear")
    else:
        raise ValueError(f"unknown discretisation method {method!r}")
    return Ad, Bd, Cd, Dd


class DiscreteTF:
    """A SISO continuous block realised as a discrete state space at step ``dt``.

    Blocks of order 0 and 1 (all the SCAS blocks but the lag-lead G_c1) are stepped on Python
    floats with the exact operations numpy performs for them (a 1-element dot product/matvec
    is ``c * x + 0.0``; the ``+ 0.0`` keeps its sign of zero); higher orders use numpy."""

    def __init__(self, num, den, dt: float, method: str = "tustin", prewarp_radps: Optional[float] = None):
        self.num, self.den = _normalize(num, den)
        self.dt = float(dt)
        self.method = method
        self.A, self.B, self.C, self.D = c2d(self.num, self.den, dt, method, prewarp_radps)
        self._n = self.A.shape[0]
        self._d = float(self.D[0, 0])
        if self._n == 1:
            self._a, self._b, self._c = float(self.A[0, 0]), float(self.B[0, 0]), float(self.C[0, 0])
        self.x = np.zeros(self._n)
        self.y = 0.0

    @property
    def x(self) -> np.ndarray:
        return np.array([self._xs]) if self._n == 1 else self._xa

    @x.setter
    def x(self, value) -> None:
        a = np.asarray(value, dtype=float)
        if self._n == 1:
            self._xs = float(a.reshape(-1)[0])
        else:
            self._xa = a

    @property
    def dc_gain(self) -> float:
        return float(self.num[-1] / self.den[-1]) if self.den[-1] != 0 else math.inf

    def reset(self, u0: float = 0.0) -> None:
        """Set the state to the steady state for a constant input ``u0`` (zero if no DC steady state)."""
        n = self.A.shape[0]
        if n == 0:
            self.x = np.zeros(0)
            self.y = float(self.D[0, 0] * u0)
            return
        M = np.eye(n) - self.A
        if abs(np.linalg.det(M)) < 1e-12:
            self.x = np.zeros(n)
        else:
            self.x = np.linalg.solve(M, self.B[:, 0] * u0)
        x = self.x
        self.y = float(self.C[0] @ x + self.D[0, 0] * u0)

    def output(self, u: float) -> float:
        """Output for input ``u`` without advancing the state."""
        n = self._n
        if n == 1:
            return (self._c * self._xs + 0.0) + self._d * u
        if n == 0:
            return 0.0 + self._d * u
        return float(self.C[0] @ self._xa + self.D[0, 0] * u)

    def step(self, u: float) -> float:
        n = self._n
        if n == 1:
            x = self._xs
            y = (self._c * x + 0.0) + self._d * u
            self._xs = (self._a * x + 0.0) + self._b * u
        elif n == 0:
            y = 0.0 + self._d * u
        else:
            y = float(self.C[0] @ self._xa + self.D[0, 0] * u)
            self._xa = self.A @ self._xa + self.B[:, 0] * u
        self.y = y
        return y

    def simulate(self, u: np.ndarray) -> np.ndarray:
        return np.array([self.step(float(v)) for v in u])


class Integrator:
    """Forward-Euler/trapezoidal integrator of ``gain * u`` with clamping anti-windup."""

    def __init__(self, dt: float, gain: float = 1.0, limit: float = math.inf, trapezoidal: bool = True):
        self.dt, self.gain, self.limit = float(dt), float(gain), float(limit)
        self.trap = trapezoidal
        self.x = 0.0
        self._u_prev = 0.0
        self.frozen = False

    def reset(self, x0: float = 0.0) -> None:
        self.x, self._u_prev, self.frozen = float(x0), 0.0, False

    def step(self, u: float, saturated_sign: int = 0) -> float:
        """Advance by one step.  ``saturated_sign`` = +1/-1 if the downstream command is saturated
        at its upper/lower limit *in the direction this state pushes* (the caller resolves the
        sign); the state is then not advanced in that direction (clamping)."""
        du = self.gain * (0.5 * (u + self._u_prev) if self.trap else u) * self.dt
        self._u_prev = u
        # np.sign(du) == saturated_sign (sign of NaN: never equal)
        if saturated_sign != 0 and ((du > 0.0) - (du < 0.0)) == saturated_sign:
            self.frozen = True
            return self.x
        self.frozen = False
        v = self.x + du
        lim = self.limit
        if lim != math.inf:                  # = float(np.clip(v, -lim, lim)), NaN propagates
            v = lim if v > lim else (-lim if v < -lim else v)
        self.x = float(v)
        return self.x

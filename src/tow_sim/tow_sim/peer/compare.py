"""Agreement metrics between two runs of the peer problem (any two codes, or one code at
two step sizes)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Series:
    """A trajectory-like pair (t, rel): what :func:`response_error` needs."""
    t: np.ndarray
    rel: np.ndarray


def richardson(coarse, fine, order: int = 2) -> Series:
    """Richardson extrapolation of two runs of one code at n and 2 n (same samples): the
    estimate (2^p fine - coarse) / (2^p - 1) of the code's n -> infinity solution, on the
    displacement from the pre-step equilibrium (the initial offset is kept from ``fine``)."""
    if coarse.t.shape != fine.t.shape or np.abs(coarse.t - fine.t).max() > 1e-9:
        raise ValueError("trajectories are not sampled at the same instants")
    k = 2.0 ** order
    resp = (k * response(fine) - response(coarse)) / (k - 1.0)
    return Series(fine.t.copy(), resp + fine.rel[0])


def shape_deviation(nodes_a: np.ndarray, nodes_b: np.ndarray) -> float:
    """Largest distance between corresponding nodes (m); both (n+1, 3) relative to P."""
    return float(np.linalg.norm(np.asarray(nodes_a) - np.asarray(nodes_b), axis=1).max())


def response(traj) -> np.ndarray:
    """End-mass displacement relative to P from its own pre-step equilibrium, (k, 3)."""
    return traj.rel - traj.rel[0]


def excursion(traj, t_from: float = 0.0) -> float:
    """Largest end-mass displacement relative to P from its pre-step equilibrium (m)."""
    sel = traj.t >= t_from - 1e-12
    return float(np.linalg.norm(response(traj)[sel], axis=1).max())


def response_error(a, b, t_from: float = 0.0) -> tuple[float, float]:
    """(largest distance between the two displacement histories, as a fraction of the
    excursion of ``a``), on the common samples from ``t_from`` on."""
    if a.t.shape != b.t.shape or np.abs(a.t - b.t).max() > 1e-9:
        raise ValueError("trajectories are not sampled at the same instants")
    sel = a.t >= t_from - 1e-12
    err = float(np.linalg.norm(response(a)[sel] - response(b)[sel], axis=1).max())
    return err, err / excursion(a, t_from)

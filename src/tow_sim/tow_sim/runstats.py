"""Per-run physics statistics shared by the headless runner and the plant node.

One :class:`RunStats` is fed every tick's :class:`~tow_sim.core.types.PlantOutputs` (before the
tick's command is applied, i.e. every state the run visits, the last one included) and gives the
summary.json keys both modes report with the same meaning:

  alpha_range_deg, beta_range_deg   vehicle angle of attack / sideslip range (deg)
  peak_tension_tug_N                largest cable force on the tug (N)
  min_segment_tension_N             smallest segment tension (N); < 0 only with the bilateral
                                    (paper's) cable: the model's cable pushing
  compression_ticks                 ticks with a negative segment tension (bilateral cable)
  slack_ticks, max_slack_segments   unilateral cable: ticks with a segment at zero tension, and the
                                    most such segments at one tick
  snap_steps, max_snap_impulse_Ns,  unilateral cable: integration steps with a slack segment pulled
  lcp_not_converged                 back taut (inelastic snap), the largest snap impulse, and the
                                    tension complementarity problems not converged (docs/physics.md)
  tension_model                     cable.tension_model of the run

Pure (no rclpy): a test checks that the core and analysis modules never import it.
"""
from __future__ import annotations

import math

import numpy as np

from .core.dynamics import O_FIXED, O_FTUGN, O_TMIN


class RunStats:
    def __init__(self, plant):
        self.plant = plant
        self.unilateral = bool(plant.unilateral)
        self.amin = math.inf
        self.amax = -math.inf
        self.bmin = math.inf
        self.bmax = -math.inf
        self.peak_T = 0.0
        self.min_T = math.inf
        self.compression_ticks = 0
        self.slack_ticks = 0
        self.max_slack = 0

    def update(self, out) -> None:
        """Account one tick's outputs (the flat buffer when the plant gives one)."""
        a, b = out.alpha, out.beta
        if a < self.amin:
            self.amin = a
        if a > self.amax:
            self.amax = a
        if b < self.bmin:
            self.bmin = b
        if b > self.bmax:
            self.bmax = b
        ob = out.flat
        if ob is not None:
            ftug, tmin = float(ob[O_FTUGN]), float(ob[O_TMIN])
        else:
            ftug, tmin = float(np.linalg.norm(out.force_on_tug_ned)), float(out.tensions.min())
        if ftug > self.peak_T:
            self.peak_T = ftug
        if tmin < self.min_T:
            self.min_T = tmin
        if tmin < 0.0:
            self.compression_ticks += 1
        elif tmin == 0.0 and self.unilateral:
            self.slack_ticks += 1
            n = self.plant.n
            ns = n - 1 if self.plant.broken else n      # a broken cable's free end has no segment
            if ob is not None:
                nz = int(np.count_nonzero(ob[O_FIXED + 6 * n:O_FIXED + 6 * n + ns] == 0.0))
            else:
                nz = int(np.count_nonzero(out.tensions[:ns] == 0.0))
            if nz > self.max_slack:
                self.max_slack = nz

    def summary(self, tension_model: str) -> dict:
        ls = self.plant.lcp_stats
        return {
            "peak_tension_tug_N": self.peak_T,
            "tension_model": tension_model,
            "min_segment_tension_N": self.min_T if math.isfinite(self.min_T) else None,
            "compression_ticks": self.compression_ticks,
            "slack_ticks": self.slack_ticks, "max_slack_segments": self.max_slack,
            "snap_steps": int(ls[4]), "max_snap_impulse_Ns": float(ls[5]),
            "lcp_not_converged": int(ls[0] + ls[2]),
            "alpha_range_deg": [math.degrees(self.amin), math.degrees(self.amax)],
            "beta_range_deg": [math.degrees(self.bmin), math.degrees(self.bmax)],
        }

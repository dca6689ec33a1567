"""The stability derivatives that are zero in the model (not in Table 1) are labelled, and they are
really zero: the vehicle aerodynamics do not respond to them (config.ZERO_DERIVATIVES is the list)."""
from __future__ import annotations

import inspect
import math
import os

import numpy as np
import pytest

from tow_sim.core import dynamics as dyn
from tow_sim.core.config import ZERO_DERIVATIVES, load_scenario
from tow_sim.core.plant import Plant

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = {"CX": 0, "CY": 1, "CZ": 2, "Cl": 3, "Cm": 4, "Cn": 5}


def _coeffs(plant, alpha=0.05, beta=-0.03, p=0.2, q=-0.1, r=0.15, da=0.01, de=-0.02, dr=0.015):
    V = 100.0
    ub, vb, wb = V * math.cos(alpha) * math.cos(beta), V * math.sin(beta), V * math.sin(alpha) * math.cos(beta)
    out = np.zeros(9)
    dyn.vehicle_aero(plant.vehp, plant.envp, ub, vb, wb, p, q, r, da, de, dr, out)
    qs = 0.5 * plant.rho * V * V * plant.cfg.vehicle.ref_area_m2
    c = plant.cfg.vehicle.ref_length_m
    return np.concatenate([out[0:3] / qs, out[3:6] / (qs * c)])


@pytest.mark.parametrize("name", sorted(ZERO_DERIVATIVES))
def test_the_model_has_no_term_for(name):
    inp, outc = ZERO_DERIVATIVES[name]
    plant = Plant(load_scenario(os.path.join(ROOT, "config", "scenarios", "towed_trim.yaml")))
    if inp in ("alpha_dot", "beta_dot"):
        # no unsteady terms: the aerodynamics are a function of the instantaneous state only
        assert "alpha_dot" not in inspect.signature(dyn.vehicle_aero.py_func).parameters
        return
    key = {"aileron": "da", "elevator": "de", "rudder": "dr"}.get(inp, inp)
    base = _coeffs(plant)
    bumped = _coeffs(plant, **{key: {"alpha": 0.05, "beta": -0.03}.get(key, 0.0) + 0.1})
    i = OUT[outc]
    assert bumped[i] == pytest.approx(base[i], abs=1e-12), (name, base[i], bumped[i])
    # the same bump does move some coefficient (the check is not vacuous)
    assert np.max(np.abs(bumped - base)) > 1e-3


def test_zero_derivatives_are_labelled_in_the_vehicle_file_and_the_docs():
    yaml_text = open(os.path.join(ROOT, "config", "vehicles", "table1.yaml")).read()
    doc = open(os.path.join(ROOT, "docs", "physics.md")).read()
    for name in ZERO_DERIVATIVES:
        assert name in yaml_text, name
        assert name in doc, name

"""Contract of the trim-table reader (tow_autopilot.core.trimtable, the module docstring):
multilinear interpolation on the grid, corners without a trim dropped and the weights
renormalised, no trim where the nearest corner has none, outside the grid in Phi_T/Theta_T no
trim, the speed clamped to the table's range, and malformed tables refused naming the file and
the key."""
import json
import math

import numpy as np
import pytest

from tow_autopilot.core.trimtable import FIELDS, TrimTable, TrimTableError

# non-uniform axes, >= 3 points each, so that the bracketing index matters
SPEEDS = [20.0, 30.0, 50.0]
PHI = [-0.4, -0.1, 0.0, 0.3]
THETA = [0.0, 0.05, 0.2]


def multilinear(V, p, t, k=1.0):
    """Any function affine in each coordinate separately: multilinear interpolation on any grid
    reproduces it exactly (up to rounding)."""
    return k * (0.1 + 0.002 * V - 0.3 * p + 0.7 * t + 0.01 * V * p - 0.02 * V * t + 1.5 * p * t
                + 0.004 * V * p * t)


def table(f=multilinear, speeds=SPEEDS, phi=PHI, theta=THETA, holes=(), fields=FIELDS, meta=None):
    def grid(k):
        return [[[None if (i, j, m) in holes else f(V, p, t, k) for m, t in enumerate(theta)]
                 for j, p in enumerate(phi)] for i, V in enumerate(speeds)]
    d = {"speeds_mps": list(speeds), "phi_t_rad": list(phi), "theta_t_rad": list(theta),
         "fields": {name: grid(1.0 + n) for n, name in enumerate(fields)}}
    if meta is not None:
        d["meta"] = meta
    return d


def test_multilinear_function_is_reproduced_inside_the_grid():
    tt = TrimTable(table())
    rng = np.random.default_rng(15)
    for _ in range(40):
        V = rng.uniform(SPEEDS[0], SPEEDS[-1])
        p = rng.uniform(PHI[0], PHI[-1])
        t = rng.uniform(THETA[0], THETA[-1])
        for n, name in enumerate(FIELDS):
            assert tt.lookup(V, p, t, name) == pytest.approx(multilinear(V, p, t, 1.0 + n), abs=1e-13)
    # on the grid nodes, the first and the last included: the node's own value
    for V in SPEEDS:
        for p in PHI:
            for t in THETA:
                assert tt.lookup(V, p, t, "elevator_rad") == pytest.approx(multilinear(V, p, t, 2.0), abs=1e-14)
    # deflections are (aileron, elevator, rudder), trim() has every field
    d = tt.deflections(42.0, 0.1, 0.1)
    np.testing.assert_allclose(d, [multilinear(42.0, 0.1, 0.1, k) for k in (1.0, 2.0, 3.0)], atol=1e-13)
    full = tt.trim(42.0, 0.1, 0.1)
    assert set(full) == set(FIELDS)
    assert full["tension_vehicle_N"] == pytest.approx(multilinear(42.0, 0.1, 0.1, 7.0), abs=1e-13)


def test_speed_is_clamped_to_the_table_range_and_a_single_speed_table_serves_every_speed():
    tt = TrimTable(table())
    for V, Vc in ((5.0, 20.0), (20.0, 20.0), (25.0, 25.0), (45.0, 45.0), (50.0, 50.0), (80.0, 50.0)):
        assert tt.lookup(V, 0.1, 0.1, "rudder_rad") == pytest.approx(multilinear(Vc, 0.1, 0.1, 3.0), abs=1e-13)
    one = TrimTable(table(speeds=[30.0]))
    for V in (10.0, 30.0, 90.0):
        assert one.lookup(V, -0.25, 0.1, "aileron_rad") == pytest.approx(multilinear(30.0, -0.25, 0.1), abs=1e-13)


def test_outside_the_grid_in_phi_or_theta_there_is_no_trim():
    tt = TrimTable(table())
    for p, t in ((-0.4 - 1e-3, 0.1), (0.3 + 1e-3, 0.1), (0.0, -1e-3), (0.0, 0.2 + 1e-3)):
        assert tt.lookup(30.0, p, t, "elevator_rad") is None
        assert tt.trim(30.0, p, t) is None
        assert tt.deflections(30.0, p, t) is None
    # the edge itself and round-off beyond it (1e-13) are inside
    for p in (0.3, 0.3 + 1e-13, -0.4 - 1e-13):
        assert tt.lookup(30.0, p, 0.2 + 1e-13, "elevator_rad") == pytest.approx(
            multilinear(30.0, p, 0.2, 2.0), abs=1e-11)


def test_corners_without_trim_are_dropped_and_the_weights_renormalised():
    # hole at (V=30, phi=0, theta=0.05); query in the cell [20,30] x [-0.1,0] x [0,0.05]
    hole = (1, 2, 1)
    tt = TrimTable(table(holes={hole}))
    V, p, t = 27.0, -0.03, 0.02             # nearest corner is (30, 0, 0) (weights 0.7, 0.7, 0.6)
    wV, wp, wt = (V - 20.0) / 10.0, (p + 0.1) / 0.1, t / 0.05
    num = den = 0.0
    for i, (Vi, a) in enumerate(((20.0, 1 - wV), (30.0, wV))):
        for j, (pj, b) in enumerate(((-0.1, 1 - wp), (0.0, wp))):
            for m, (tm, c) in enumerate(((0.0, 1 - wt), (0.05, wt))):
                if (i, j, m) == (1, 1, 1):
                    continue
                num += a * b * c * multilinear(Vi, pj, tm, 2.0)
                den += a * b * c
    assert den < 0.9
    got = tt.lookup(V, p, t, "elevator_rad")
    assert got == pytest.approx(num / den, rel=1e-12)
    assert got != pytest.approx(multilinear(V, p, t, 2.0), rel=1e-6)       # the hole does change it
    # the nearest corner itself without trim: no trim at all
    assert tt.lookup(29.0, -0.01, 0.045, "elevator_rad") is None
    assert tt.trim(29.0, -0.01, 0.045) is None


@pytest.mark.parametrize("missing", ["aileron_rad", "elevator_rad", "rudder_rad"])
def test_no_trim_when_any_deflection_is_missing(missing):
    """A table written partially (one surface's trim missing at a node) has no trim there: the
    other deflections alone are no trim point; a missing non-deflection field is reported None."""
    d = table()
    d["fields"][missing][0][0][0] = None
    d["fields"]["beta_rad"][2][3][2] = None
    tt = TrimTable(d)
    assert tt.trim(20.0, -0.4, 0.0) is None
    assert tt.deflections(20.0, -0.4, 0.0) is None
    full = tt.trim(50.0, 0.3, 0.2)
    assert full["beta_rad"] is None and full["aileron_rad"] == pytest.approx(multilinear(50.0, 0.3, 0.2))


def test_load_keeps_the_source_and_the_meta(tmp_path):
    meta = {"scenario": "config/scenarios/x.yaml", "cable_length_m": 50.0}
    p = tmp_path / "t.json"
    p.write_text(json.dumps(table(meta=meta)), encoding="utf-8")
    tt = TrimTable.load(str(p))
    assert tt.source == str(p) and tt.meta == meta
    assert tt.lookup(30.0, 0.0, 0.05, "alpha_rad") == pytest.approx(multilinear(30.0, 0.0, 0.05, 4.0))
    assert TrimTable(table()).meta == {}
    # the shipped tables load and give their own node values
    d = json.load(open("config/trim_tables/paper_vehicle_50m.json"))
    shipped = TrimTable(d)
    j, m = len(d["phi_t_rad"]) // 2, len(d["theta_t_rad"]) // 2
    v = d["fields"]["elevator_rad"][0][j][m]
    if v is not None:
        assert shipped.lookup(d["speeds_mps"][0], d["phi_t_rad"][j], d["theta_t_rad"][m], "elevator_rad") == v


def _err(d, source="tab.json"):
    with pytest.raises(TrimTableError) as ei:
        TrimTable(d, source=source)
    return str(ei.value)


@pytest.mark.parametrize("key", ["speeds_mps", "phi_t_rad", "theta_t_rad", "fields"])
def test_missing_key_is_named(key):
    d = table()
    del d[key]
    assert _err(d) == f"tab.json: missing key {key}"


@pytest.mark.parametrize("axis", ["speeds_mps", "phi_t_rad", "theta_t_rad"])
@pytest.mark.parametrize("bad", ["empty", "repeated", "decreasing", "nested"])
def test_axis_must_be_a_non_empty_increasing_list(axis, bad):
    d = table()
    good = d[axis]
    d[axis] = {"empty": [], "repeated": [good[0], good[0]] + good[1:],
               "decreasing": good[::-1], "nested": [good, good]}[bad]
    assert _err(d) == f"tab.json: {axis} must be a non-empty increasing list"


def test_field_shape_and_the_deflections_are_checked():
    d = table()
    d["fields"]["alpha_rad"] = d["fields"]["alpha_rad"][:2]
    assert _err(d) == "tab.json: fields.alpha_rad has shape (2, 4, 3), expected (3, 4, 3)"
    for k in ("aileron_rad", "elevator_rad", "rudder_rad"):
        d = table()
        del d["fields"][k]
        assert _err(d) == f"tab.json: fields.{k} missing"
    assert math.isfinite(TrimTable(table(fields=("aileron_rad", "elevator_rad", "rudder_rad")))
                         .lookup(30.0, 0.0, 0.0, "rudder_rad"))

"""The bad-command table of docs/interfaces.md §6.2 at the parsers the plant uses.

The plant node decodes /tow/autopilot/surface_cmd with tow_msgs_py.fastcdr_decode (raw CDR);
convert.parse_surface_cmd is the reference.  Every row of the table (and the velocity/effort
lengths, which §6.2 allows to be empty or of the names' length) must give the same reason on
both, and an accepted command the same deflections, in the contract's order.
"""
import math

import numpy as np
import pytest
from rclpy.serialization import serialize_message

from tow_msgs_py import convert as C
from tow_msgs_py import fastcdr_decode as D
from tow_msgs_py import topics as T

NAMES = list(T.SURFACE_NAMES)
TK = C.tick_ns(7, 100)


def _both(msg, expected=None):
    """(reason or None, defl or None) from convert and from fastcdr_decode."""
    out = []
    for parse, arg in ((C.parse_surface_cmd, msg), (D.parse_surface_cmd, serialize_message(msg))):
        try:
            d = parse(arg, expected) if expected is not None else parse(arg)
            out.append((None, np.asarray(d["defl_cmd"]).tolist(), d["t_ns"]))
        except C.SurfaceCmdError as exc:
            out.append((exc.reason, None, None))
    assert out[0] == out[1], out
    return out[0]


@pytest.mark.parametrize("velocity,effort,reason", [
    ((), (), None), ((0.1, 0.2, 0.3), (), None), ((), (1.0, 2.0, 3.0), None),
    ((0.1, 0.2, 0.3), (1.0, 2.0, 3.0), None),
    ((0.1, 0.2), (), "bad_length"), ((), (1.0,), "bad_length"),
    ((0.1, 0.2, 0.3, 0.4), (), "bad_length"), ((0.1, 0.2, 0.3), (1.0, 2.0), "bad_length"),
])
def test_velocity_and_effort_lengths(velocity, effort, reason):
    msg = C.joint_state_msg(TK, NAMES, [0.01, -0.02, 0.03], velocity, effort)
    got = _both(msg)
    assert got[0] == reason
    if reason is None:
        assert got[1] == [0.01, -0.02, 0.03] and got[2] == TK     # velocity/effort ignored


@pytest.mark.parametrize("names,position,reason", [
    (["aileron", "elevator", "flap"], [0, 0, 0], "bad_names"),
    (["aileron", "aileron", "rudder"], [0, 0, 0], "bad_names"),
    (["aileron", "elevator"], [0, 0], "bad_names"),
    (["aileron", "elevator", "rudder", "flap"], [0, 0, 0, 0], "bad_names"),
    (NAMES, [0.0, 0.0], "bad_length"),
    (NAMES, [0.0, 0.0, 0.0, 0.0], "bad_length"),
    (NAMES, [0.0, math.nan, 0.0], "non_finite"),
    (NAMES, [math.inf, 0.0, 0.0], "non_finite"),
    (NAMES, [0.0, 0.0, -math.inf], "non_finite"),
])
def test_each_row_of_the_table_gives_its_reason(names, position, reason):
    assert _both(C.joint_state_msg(TK, names, position))[0] == reason


def test_names_in_any_order_are_reordered_and_out_of_range_is_not_rejected():
    got = _both(C.joint_state_msg(TK, ["rudder", "aileron", "elevator"], [0.3, 0.1, 0.2]))
    assert got == (None, [0.1, 0.2, 0.3], TK)
    # a deflection beyond any actuator limit parses: the plant clamps it (reason out_of_range)
    assert _both(C.joint_state_msg(TK, NAMES, [5.0, -5.0, 0.0]))[1] == [5.0, -5.0, 0.0]


def test_stamp_checked_against_the_current_tick():
    msg = C.surface_cmd_msg(TK, [0.0, 0.0, 0.0])
    assert _both(msg, TK)[0] is None
    assert _both(msg, TK + 10_000_000)[0] == "bad_stamp"
    assert _both(msg, TK - 10_000_000)[0] == "bad_stamp"
    # the plant counts exactly the table's reasons (summary.json rejected_by_reason)
    assert T.REJECT_REASONS == ("bad_names", "bad_length", "non_finite", "bad_stamp")

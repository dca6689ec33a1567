"""The launcher's stdio protocol (tow_runtime.protocol): every event round-trips through its
control line, unknown events / fields are refused with a reason, the commands parse."""
import dataclasses

import numpy as np
import pytest

from tow_runtime import protocol as P


@pytest.mark.parametrize("cls", list(P.EVENTS.values()))
def test_every_event_round_trips(cls):
    kw = {}
    for f in dataclasses.fields(cls):
        if f.name == "node":
            kw[f.name] = "tow_plant"
        elif f.type in ("float", "Optional[float]"):
            kw[f.name] = 1.25
        elif f.type in ("int", "Optional[int]"):
            kw[f.name] = 7
        elif f.type in ("str", "Optional[str]"):
            kw[f.name] = "x"
        elif f.type in ("dict", "Optional[dict]"):
            kw[f.name] = {"/clock": 3}
        elif f.type == "Optional[bool]":
            kw[f.name] = True
    ev = cls(**kw)
    line = P.format_line(ev)
    assert line.startswith(P.CTRL_PREFIX) and "\n" not in line
    back = P.parse_line(line)
    assert type(back) is cls and back == ev


def test_numpy_values_are_written_as_json_numbers():
    line = P.format_line(P.Done(node="tow_plant", physics={"v": np.arange(3.0), "n": np.int64(4)}))
    assert P.parse_line(line).physics == {"v": [0.0, 1.0, 2.0], "n": 4}


def test_fields_left_unset_are_not_written():
    line = P.format_line(P.Ready(node="tow_tug"))
    assert line == P.CTRL_PREFIX + '{"event": "ready", "node": "tow_tug"}'


def test_log_lines_are_not_events_and_bad_control_lines_are_refused():
    assert P.parse_line("[INFO] something") is None
    with pytest.raises(P.ProtocolError, match="unknown event 'nope'"):
        P.parse_line(P.CTRL_PREFIX + '{"event": "nope"}')
    with pytest.raises(P.ProtocolError, match="unknown field"):
        P.parse_line(P.CTRL_PREFIX + '{"event": "ready", "colour": 1}')
    with pytest.raises(P.ProtocolError, match="not JSON"):
        P.parse_line(P.CTRL_PREFIX + "{")
    with pytest.raises(P.ProtocolError, match="without 'event'"):
        P.parse_line(P.CTRL_PREFIX + "[1]")


def test_commands():
    assert P.parse_command("go\n") == P.Command(P.GO)
    assert P.parse_command(" stop ") == P.Command(P.STOP)
    assert P.parse_command("exit") == P.Command(P.EXIT)
    c = P.parse_command(P.expect_line({"/clock": 101}))
    assert c.kind == P.EXPECT and c.expect == {"/clock": 101}
    assert P.parse_command("") is None and P.parse_command("bogus") is None
    assert P.parse_command(P.stop_line(["tow_tug", "tow_sensors"])) == \
        P.Command(P.STOP, nodes=["tow_tug", "tow_sensors"])
    assert P.stop_line() == "stop"


def test_node_names_and_roles_are_inverse():
    assert {P.ROLE_OF[n]: n for n in P.NAMES.values()} == P.NAMES

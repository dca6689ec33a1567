"""Decoding of messages that come from outside the bench, with rclpy's own deserializer.

The bench's own topics are encoded by :mod:`tow_msgs_py.fastcdr` (plain CDR, little endian) and
decoded by the fast path :mod:`tow_msgs_py.fastcdr_decode`.  What a flight computer or an
operator sends may come from another RMW, another DDS vendor or another Fast DDS setting: big
endian CDR, XCDR2 (DDS-XTypes 1.3 encapsulation ``00 06`` / ``00 07``), delimited or parameter
lists.  Those bytes are decoded here by ``rclpy.serialization.deserialize_message`` (Fast CDR,
the decoder the RMW itself uses) and then parsed by the :mod:`tow_msgs_py.convert` parser of the
topic, so every check and every value is the convert parser's.  What rclpy cannot decode is
rejected with :class:`ExternalDecodeError` (a :class:`fastcdr_decode.CdrDecodeError`, i.e. a
ValueError) whose message names the topic, the contract type and the encapsulation, e.g.::

    /tow/autopilot/surface_cmd: the bytes are not a sensor_msgs/msg/JointState in
    XCDR2 little endian (rclpy: ...)

A publisher of another *type* on a contract topic never reaches a subscriber (DDS matches
writers and readers by type name); :func:`type_mismatches` names such publishers from the ROS
graph, which is how the nodes report them (``Runtime.matched``).

Not a core (rclpy).
"""
from __future__ import annotations

from rclpy.serialization import deserialize_message

from . import convert as C
from . import topics as TP
from .fastcdr_decode import CdrDecodeError

__all__ = ["ExternalDecodeError", "ENCAPSULATIONS", "encapsulation_name", "deserialize",
           "parse_surface_cmd", "parse_autopilot_command", "type_mismatches"]

#: DDS encapsulation identifiers (RTPS 2.5 Table 10.3 / DDS-XTypes 1.3 Table 60)
ENCAPSULATIONS = {
    0x0000: "plain CDR big endian", 0x0001: "plain CDR little endian",
    0x0002: "parameter-list CDR big endian", 0x0003: "parameter-list CDR little endian",
    0x0006: "XCDR2 big endian", 0x0007: "XCDR2 little endian",
    0x0008: "delimited XCDR2 big endian", 0x0009: "delimited XCDR2 little endian",
    0x000A: "parameter-list XCDR2 big endian", 0x000B: "parameter-list XCDR2 little endian",
}


class ExternalDecodeError(CdrDecodeError):
    """Bytes from outside the bench that rclpy cannot decode as the contract type of the topic."""


def encapsulation_name(data) -> str:
    """'XCDR2 little endian', ... of a serialized message's first two bytes."""
    if len(data) < 4:
        return f"a {len(data)}-byte buffer (no encapsulation header)"
    eid = data[0] << 8 | data[1]
    return ENCAPSULATIONS.get(eid, f"unknown encapsulation 0x{eid:04x}")


def deserialize(topic: str, data):
    """The rclpy message of the contract type of ``topic`` in ``data`` (any encapsulation Fast
    CDR reads); ExternalDecodeError naming topic, type and encapsulation otherwise."""
    row = TP.topic(topic)
    enc = encapsulation_name(data)
    if len(data) < 4 or (data[0] << 8 | data[1]) not in ENCAPSULATIONS:
        raise ExternalDecodeError(f"{topic}: not a {row.type} message: {enc}")
    try:
        return deserialize_message(bytes(data), row.msg_class)
    except Exception as exc:  # noqa: BLE001 - rclpy raises RMWError / TypeError / others
        detail = str(exc).split(", at ")[0]
        raise ExternalDecodeError(f"{topic}: the bytes are not a {row.type} in {enc} "
                                  f"(rclpy: {detail})") from None


def parse_surface_cmd(data, expected_t_ns: int | None = None) -> dict:
    """= fastcdr_decode.parse_surface_cmd for a flight computer's bytes in any encapsulation:
    convert.parse_surface_cmd on rclpy's message (SurfaceCmdError with its reason), or
    ExternalDecodeError."""
    return C.parse_surface_cmd(deserialize(TP.SURFACE_CMD, data), expected_t_ns)


def parse_autopilot_command(data) -> dict:
    """= convert.parse_autopilot_command of an operator's bytes in any encapsulation
    (CommandError as there, ExternalDecodeError for undecodable bytes)."""
    return C.parse_autopilot_command(deserialize(TP.AUTOPILOT_COMMAND, data))


def type_mismatches(node, topic: str) -> list[str]:
    """'<node> publishes <type>' for each publisher on ``topic`` (ROS graph of ``node``) whose
    type is not the contract's; [] when every publisher has the contract type."""
    want = TP.topic(topic).type
    out = []
    for info in node.get_publishers_info_by_topic(topic):
        if info.topic_type != want:
            known = info.node_name and not info.node_name.startswith("_NODE_NAME_UNKNOWN")
            name = (info.node_namespace.rstrip("/") + "/" + info.node_name) if known \
                else "a publisher (node not yet discovered)"
            out.append(f"{name} publishes {info.topic_type} (the contract type is {want})")
    return out

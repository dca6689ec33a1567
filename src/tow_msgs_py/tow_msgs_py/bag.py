"""MCAP bags written the way rosbag2 (Jazzy, rosbag2_storage_mcap) writes them.

What rosbag2 writes and this module reproduces:
  * header profile ``ros2``; no chunk compression (rosbag2's default storage preset);
  * one schema per message type: name ``pkg/msg/Name``, encoding ``ros2msg``, data = the .msg
    text of the type followed, for every nested type not yet emitted (depth first, sorted
    per level), by ``"\\n" + "=" * 80 + "\\nMSG: pkg/Name\\n" + <its .msg text>`` (the
    LocalMessageDefinitionSource algorithm of rosbag2_cpp; .msg files are read from
    ``<prefix>/share/<pkg>/msg/`` via the ament index);
  * channels with message encoding ``cdr`` and metadata ``offered_qos_profiles`` (the YAML of
    :func:`tow_msgs_py.qos.offered_qos_profiles_yaml`) and ``topic_type_hash`` (RIHS01 hash
    from the type's generated .json description);
  * messages: log_time = receive time, publish_time = send time, sequence 0.  Here both default
    to the simulation stamp given to :meth:`BagWriter.write`;
  * a metadata record named ``rosbag2`` with key ``serialized_metadata`` = the YAML of
    rosbag2_storage::BagMetadata (version 9) - written once when the file is opened (empty,
    like ``SequentialWriter::open``) and again with the final counts on :meth:`BagWriter.close`.
Differences (harmless to readers): the header's library string names this module; chunk CRCs
are written (rosbag2 sets noChunkCRC); no metadata.yaml directory is created (a single .mcap
file, which ``ros2 bag`` and rosbags read directly).

Crash safety: every finished chunk is handed to the kernel at once (unbuffered ``os.write``),
so a SIGKILL loses only the chunk being built: at most ``chunk_size`` bytes of serialized
messages (default 256 KiB, about a quarter of a second of the full contract at 100 Hz) and at
most ``max_chunk_interval_s`` of wall time (default 1 s), whichever is reached first.  (An OS
crash can lose what the kernel had not written to disk.)  Such a file has no summary/footer:
:func:`read_messages` reads it as is (stream reader, stops at the truncation) and
:func:`recover` rewrites it as a finalised bag.
"""
from __future__ import annotations

import json
import os
import re
import struct
import sys
import time
from functools import lru_cache
from typing import Iterator

import mcap
from mcap.exceptions import McapError
from mcap.records import Channel, Message, MessageIndex, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer
from rclpy.serialization import deserialize_message, serialize_message

from . import qos as Q
from .internals import mcap_chunk_buffer as _chunk_buffer
from .internals import mcap_fast_path
from .topics import TOPICS, msg_class, split_type

__all__ = ["BagWriter", "recover", "read_messages", "read_raw", "message_definition",
           "canonical_cdr",
           "type_hash", "ROSBAG2_METADATA_VERSION", "DEFAULT_CHUNK_SIZE"]

ROSBAG2_METADATA_VERSION = 9
DEFAULT_CHUNK_SIZE = 256 * 1024
_INT64_MAX = 9223372036854775807
_TABLE = {t.name: t for t in TOPICS}
_MSG_HEAD = struct.Struct("<BQHIQQ")   # Message record: opcode, length, fields
_LIBRARY = f"tow_msgs_py.bag (mcap-python {getattr(mcap, '__version__', '?')})"


# --------------------------------------------------------------------------- definitions
def _share_dir(pkg: str) -> str:
    try:
        from ament_index_python.packages import get_package_share_directory
        return get_package_share_directory(pkg)
    except Exception:  # noqa: BLE001 - ament index absent/misconfigured: use this prefix
        d = os.path.join(sys.prefix, "share", pkg)
        if os.path.isdir(d):
            return d
        raise LookupError(f"package {pkg!r} not found (AMENT_PREFIX_PATH / {sys.prefix})")


_PKG_TYPE = re.compile(r"^([a-zA-Z0-9_]+)/(?:msg/|srv/)?([a-zA-Z0-9_]+)$")
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
               "int32", "uint32", "int64", "uint64", "string"}


@lru_cache(maxsize=None)
def _msg_text(type_name: str) -> tuple[str, tuple[str, ...]]:
    m = _PKG_TYPE.match(type_name)
    if not m:
        raise ValueError(f"message type name not understood: {type_name!r}")
    pkg, name = m.group(1), m.group(2)
    path = os.path.join(_share_dir(pkg), "msg", name + ".msg")
    with open(path, "r", encoding="utf-8", newline="") as fh:   # bytes as rosbag2 reads them
        text = fh.read()
    deps = set()
    for fm in _FIELD_TYPE.finditer(text):
        t = fm.group(1)
        if t in _PRIMITIVES:
            continue
        deps.add(t if "/" in t else f"{pkg}/{t}")
    return text, tuple(sorted(deps))


def message_definition(type_str: str) -> str:
    """The ``ros2msg`` schema text rosbag2 stores for ``pkg/msg/Name``."""
    seen: set[str] = set()

    def rec(t: str, depth: int) -> str:
        if depth <= 0:
            raise RuntimeError(f"max recursion depth resolving {type_str}")
        text, deps = _msg_text(t)
        out = text
        for dep in deps:
            if dep not in seen:
                seen.add(dep)
                out += "\n" + "=" * 80 + "\nMSG: " + dep + "\n" + rec(dep, depth - 1)
        return out

    return rec(type_str, 50)


@lru_cache(maxsize=None)
def type_hash(type_str: str) -> str:
    """RIHS01 type description hash of ``pkg/msg/Name`` ('' if unavailable)."""
    pkg, sub, name = split_type(type_str)
    try:
        with open(os.path.join(_share_dir(pkg), sub, name + ".json"), encoding="utf-8") as fh:
            d = json.load(fh)
        full = f"{pkg}/{sub}/{name}"
        for h in d.get("type_hashes", []):
            if h.get("type_name") == full:
                return h["hash_string"]
    except (OSError, ValueError, LookupError):
        pass
    return ""


@lru_cache(maxsize=None)
def _may_end_padded(type_str: str) -> bool:
    """Whether the type's last field is (or ends with) a sequence: Fast CDR may then write
    alignment padding for an empty trailing sequence."""
    fields = msg_class(type_str).get_fields_and_field_types()
    if not fields:
        return False
    last = list(fields.values())[-1]
    if last.startswith("sequence<"):
        return True
    base = last.split("[")[0]
    if "/" in base and not base.startswith("string"):
        pkg, name = base.split("/")[0], base.split("/")[-1]
        return _may_end_padded(f"{pkg}/msg/{name}")
    return False


def _ends_with_empty_seq(msg) -> bool:
    """Whether the last field of ``msg`` (following the last element of message sequences and
    nested messages) is an empty sequence: the only case with trailing alignment padding."""
    while True:
        fields = msg.get_fields_and_field_types()
        if not fields:
            return False
        name, ftype = list(fields.items())[-1]
        val = getattr(msg, name)
        if ftype.startswith("sequence<"):
            if len(val) == 0:
                return True
            last = val[-1]
            if not hasattr(last, "get_fields_and_field_types"):
                return False
            msg = last
        elif hasattr(val, "get_fields_and_field_types"):
            msg = val
        elif ftype.endswith("]") and len(val) and hasattr(val[-1], "get_fields_and_field_types"):
            msg = val[-1]
        else:
            return False


def canonical_cdr(data: bytes, cls, msg=None) -> bytes:
    """Drop whole 4-byte words of trailing alignment padding from a CDR buffer.

    Fast CDR (Jazzy) aligns before the elements of an *empty* trailing sequence of 8-byte
    elements (e.g. a JointState with an empty ``effort``), leaving up to 4 bytes of (uninitialised)
    padding after the last field; rosbags rejects such buffers ("CDR message size mismatch").
    A word is dropped only if the shortened buffer still deserialises (rclpy / Fast CDR) to a
    message equal to ``msg`` (the original), so the result decodes identically everywhere."""
    if msg is None:
        msg = deserialize_message(data, cls)
    if not _ends_with_empty_seq(msg):
        return data
    while len(data) >= 8 and len(data) % 4 == 0:
        cand = data[:-4]
        try:
            ok = deserialize_message(cand, cls) == msg
        except Exception:  # noqa: BLE001 - the word was content, not padding
            ok = False
        if not ok:
            break
        data = cand
    return data


def _type_of(msg) -> str:
    mod = type(msg).__module__.split(".")      # e.g. nav_msgs.msg._odometry
    return f"{mod[0]}/{mod[1]}/{type(msg).__name__}"


# --------------------------------------------------------------------------- writer
class _FdStream:
    """Unbuffered binary sink with tell(): bytes reach the kernel at each write()."""

    def __init__(self, path: str):
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self._pos = 0

    def write(self, data) -> int:
        mv = memoryview(data)
        while len(mv):
            n = os.write(self._fd, mv)
            mv = mv[n:]
            self._pos += n
        return len(data)

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        pass

    def fsync(self) -> None:
        os.fsync(self._fd)

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


class _FastMessageIndex(MessageIndex):
    """mcap's MessageIndex with a one-pack ``write`` (same bytes: tests/test_bag.py).  mcap's
    writes each (timestamp, offset) with two 8-byte struct calls, which at ~13 messages per
    control tick was a large part of a headless run's recording cost."""

    def write(self, stream) -> None:
        recs = self.records
        k = len(recs)
        stream.write(struct.pack(f"<BQHI{2 * k}Q", 0x07, 6 + 16 * k, self.channel_id, 16 * k,
                                 *[v for r in recs for v in r]))


class BagWriter:
    """Write a rosbag2-compatible MCAP file.

    ``BagWriter(path, chunk_size=262144, max_chunk_interval_s=1.0, custom_data=None)``;
    ``write(topic, msg_or_bytes, t_ns)``; ``close()`` (or use as a context manager).

    Channels are registered on first write: contract topics from the topic table (type and QoS
    profile), others with :meth:`add_topic` first.  Also see the module doc for the crash
    guarantee.  ``canonical=True`` stores CDR without Fast CDR's trailing padding words
    (:func:`canonical_cdr`; only for types ending with a sequence) so rosbags can read
    every message; values are unchanged."""

    def __init__(self, path: str, chunk_size: int = DEFAULT_CHUNK_SIZE,
                 max_chunk_interval_s: float = 1.0, custom_data: dict | None = None,
                 ros_distro: str | None = None, canonical: bool = True):
        self.path = os.fspath(path)
        self.canonical = bool(canonical)
        self.chunk_size = int(chunk_size)
        self.max_chunk_interval_s = float(max_chunk_interval_s)
        self._stream = _FdStream(self.path)
        self._w = Writer(self._stream, chunk_size=self.chunk_size,
                         compression=CompressionType.NONE)
        self._w.start(profile="ros2", library=_LIBRARY)
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._topics: dict[str, dict] = {}      # name -> {type, qos_yaml, hash, count}
        self._start = None
        self._end = None
        self._count = 0
        self._closed = False
        self._custom = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self._distro = ros_distro or os.environ.get("ROS_DISTRO") or "jazzy"
        self._last_pos = self._stream.tell()
        self._last_chunk_wall = time.monotonic()
        self._w.add_metadata("rosbag2", {"serialized_metadata": self._metadata_yaml()})

    # -- topics
    def add_topic(self, name: str, type_str: str, qos=None, offered_qos_yaml: str | None = None,
                  topic_type_hash: str | None = None, schema_text: str | None = None) -> int:
        """Register a channel explicitly.  ``qos``: QoSProfile, profile name or list (default:
        the table's profile for contract topics, else ``lockstep``); ``offered_qos_yaml``
        overrides it with a ready string (e.g. what a recorder discovered); ``schema_text``
        overrides the definition read from the installed .msg files."""
        if name in self._channels:
            if self._topics[name]["type"] != type_str:
                raise ValueError(f"{name}: already registered as {self._topics[name]['type']}")
            return self._channels[name]
        if type_str not in self._schemas:
            self._schemas[type_str] = self._w.register_schema(
                name=type_str, encoding="ros2msg",
                data=(message_definition(type_str) if schema_text is None
                      else schema_text).encode("utf-8"))
        if offered_qos_yaml is None:
            if qos is None:
                qos = _TABLE[name].qos if name in _TABLE else "lockstep"
            offered_qos_yaml = Q.offered_qos_profiles_yaml(qos)
        h = type_hash(type_str) if topic_type_hash is None else topic_type_hash
        cid = self._w.register_channel(
            topic=name, message_encoding="cdr", schema_id=self._schemas[type_str],
            metadata={"offered_qos_profiles": offered_qos_yaml, "topic_type_hash": h})
        self._channels[name] = cid
        self._topics[name] = {"type": type_str, "qos": offered_qos_yaml, "hash": h, "count": 0}
        return cid

    # -- messages
    def write(self, topic: str, msg, t_ns: int, publish_time_ns: int | None = None) -> None:
        """Append one message.  ``msg``: an rclpy message or CDR bytes; ``t_ns``: log time
        (integer ns, the simulation stamp); ``publish_time_ns`` defaults to ``t_ns``."""
        if self._closed:
            raise ValueError("BagWriter is closed")
        if isinstance(msg, (bytes, bytearray, memoryview)):
            data = bytes(msg)
            if topic not in self._channels:
                if topic not in _TABLE:
                    raise KeyError(f"{topic}: not a contract topic; call add_topic() first")
                self.add_topic(topic, _TABLE[topic].type)
            tstr = self._topics[topic]["type"]
            if len(data) >= 4 and (data[0] != 0 or data[1] != 1):
                # another encapsulation (an outside publisher's XCDR2, big-endian CDR): stored
                # as plain little-endian CDR like every other message (rclpy re-encodes it)
                try:
                    data = serialize_message(deserialize_message(data, msg_class(tstr)))
                except Exception:  # noqa: BLE001 - undecodable bytes are stored as received
                    pass
            if self.canonical and _may_end_padded(tstr):
                try:
                    data = canonical_cdr(data, msg_class(tstr))
                except Exception:  # noqa: BLE001 - undecodable bytes are stored as received
                    pass
        else:
            if topic not in self._channels:
                tstr = _TABLE[topic].type if topic in _TABLE else _type_of(msg)
                self.add_topic(topic, tstr)
            if _type_of(msg) != self._topics[topic]["type"]:
                raise TypeError(f"{topic}: expected {self._topics[topic]['type']}, "
                                f"got {_type_of(msg)}")
            data = serialize_message(msg)
            if self.canonical and _may_end_padded(self._topics[topic]["type"]):
                data = canonical_cdr(data, type(msg), msg)
        t = int(t_ns)
        if t < 0:
            raise ValueError("log time must be >= 0 ns")
        self._w.add_message(channel_id=self._channels[topic], log_time=t, data=data,
                            publish_time=t if publish_time_ns is None else int(publish_time_ns),
                            sequence=0)
        self._topics[topic]["count"] += 1
        self._count += 1
        self._start = t if self._start is None else min(self._start, t)
        self._end = t if self._end is None else max(self._end, t)
        self._maybe_flush_by_time()

    def write_raw(self, topic: str, data: bytes, t_ns: int) -> None:
        """Append CDR bytes exactly as given (no canonicalisation, no type check): the fast path
        for encoders that emit canonical CDR (tow_msgs_py.fastcdr).  Log/publish time = t_ns."""
        self.write_raw_many(((topic, data),), t_ns)

    def write_raw_many(self, items, t_ns: int) -> None:
        """:meth:`write_raw` for each ``(topic, data)`` of the sequence ``items``, in order, all
        at ``t_ns``.
        Contract topics are registered on first use as :meth:`write` does.  Appends the Message
        records to the open chunk directly (what mcap's Writer.add_message does, for the pinned
        mcap 1.6; falls back to add_message if its internals differ)."""
        if self._closed:
            raise ValueError("BagWriter is closed")
        t = t_ns if t_ns.__class__ is int else int(t_ns)
        if t < 0:
            raise ValueError("log time must be >= 0 ns")
        if not items:
            return
        fast = self._fast_path()
        chans, topics = self._channels, self._topics
        if fast:
            cb, st, finalize, chunk_size = fast
            buf = _chunk_buffer(cb)
            mi = cb.message_indices
            counts = st.channel_message_counts
            pack = _MSG_HEAD.pack
        for topic, data in items:
            cid = chans.get(topic)
            if cid is None:
                if topic not in _TABLE:
                    raise KeyError(f"{topic}: not a contract topic; call add_topic() first")
                cid = self.add_topic(topic, _TABLE[topic].type)
                if fast:
                    buf = _chunk_buffer(cb)
            if fast:        # = ChunkBuilder.add_message + Writer.add_message's statistics
                pos = buf.tell()
                if cb.num_messages == 0 or t < cb.message_start_time:
                    cb.message_start_time = t
                if t > cb.message_end_time:
                    cb.message_end_time = t
                idx = mi.get(cid)
                if not idx:
                    idx = mi[cid] = _FastMessageIndex(channel_id=cid, records=[])
                idx.records.append((t, pos))
                cb.num_messages += 1
                buf.write(pack(0x05, 22 + len(data), cid, 0, t, t))
                buf.write(data)
                if st.message_count == 0 or t < st.message_start_time:
                    st.message_start_time = t
                if t > st.message_end_time:
                    st.message_end_time = t
                counts[cid] += 1
                st.message_count += 1
                if buf.tell() > chunk_size:
                    finalize()
                    buf = _chunk_buffer(cb)
            else:
                self._w.add_message(channel_id=cid, log_time=t, data=data, publish_time=t,
                                    sequence=0)
            topics[topic]["count"] += 1
            self._count += 1
        self._start = t if self._start is None else min(self._start, t)
        self._end = t if self._end is None else max(self._end, t)
        self._maybe_flush_by_time()

    def _fast_path(self):
        """(chunk builder, statistics, finalize, chunk size) of the pinned mcap Writer, whose
        internals the raw paths append to directly (tow_msgs_py.internals); False if they differ
        (then add_message)."""
        fast = getattr(self, "_raw_fast", None)
        if fast is None:
            fast = self._raw_fast = mcap_fast_path(self._w)
        return fast

    def channel_id(self, topic: str) -> int:
        """The channel id of ``topic``, registering a contract topic on first use."""
        cid = self._channels.get(topic)
        if cid is None:
            if topic not in _TABLE:
                raise KeyError(f"{topic}: not a contract topic; call add_topic() first")
            cid = self.add_topic(topic, _TABLE[topic].type)
        return cid

    def write_block(self, block, index: dict, count: int, t_lo: int, t_hi: int) -> None:
        """Append pre-built MCAP Message records (``tow_msgs_py.fastcdr_block``) to the open
        chunk.  ``block``: bytes-like, the records back to back; ``index``: ``{channel_id:
        [(log_time_ns, offset of the record in block), ...]}`` (offsets ascending), channels
        registered (:meth:`channel_id`); ``count`` records in all, log times in [t_lo, t_hi].
        Same file as writing the messages one by one with :meth:`write_raw` (the records land in
        one chunk, which may therefore exceed ``chunk_size`` by up to one block)."""
        if self._closed:
            raise ValueError("BagWriter is closed")
        if not count:
            return
        if t_lo < 0:
            raise ValueError("log time must be >= 0 ns")
        topic_of = {c: n for n, c in self._channels.items()}
        topics = self._topics
        fast = self._fast_path()
        if fast:
            cb, st, finalize, chunk_size = fast
            buf = _chunk_buffer(cb)
            base = buf.tell()
            buf.write(block)
            mi = cb.message_indices
            counts = st.channel_message_counts
            for cid, recs in index.items():
                idx = mi.get(cid)
                if not idx:
                    idx = mi[cid] = _FastMessageIndex(channel_id=cid, records=[])
                idx.records.extend([(t, base + o) for t, o in recs])
                counts[cid] += len(recs)
                topics[topic_of[cid]]["count"] += len(recs)
            if cb.num_messages == 0 or t_lo < cb.message_start_time:
                cb.message_start_time = t_lo
            if t_hi > cb.message_end_time:
                cb.message_end_time = t_hi
            cb.num_messages += count
            if st.message_count == 0 or t_lo < st.message_start_time:
                st.message_start_time = t_lo
            if t_hi > st.message_end_time:
                st.message_end_time = t_hi
            st.message_count += count
            if buf.tell() > chunk_size:
                finalize()
        else:
            mv = memoryview(block)
            for o, t, cid in sorted((o, t, cid) for cid, recs in index.items() for t, o in recs):
                n = int.from_bytes(mv[o + 1:o + 9], "little") - 22
                self._w.add_message(channel_id=cid, log_time=t, publish_time=t, sequence=0,
                                    data=bytes(mv[o + 31:o + 31 + n]))
                topics[topic_of[cid]]["count"] += 1
        self._count += count
        self._start = t_lo if self._start is None else min(self._start, t_lo)
        self._end = t_hi if self._end is None else max(self._end, t_hi)
        self._maybe_flush_by_time()

    def _maybe_flush_by_time(self) -> None:
        pos = self._stream.tell()
        now = time.monotonic()
        if pos != self._last_pos:            # the writer just emitted a (size-full) chunk
            self._last_pos, self._last_chunk_wall = pos, now
        elif now - self._last_chunk_wall >= self.max_chunk_interval_s:
            self.flush()

    def flush(self) -> None:
        """End the current chunk and hand it to the kernel."""
        self._w.flush()
        self._last_pos, self._last_chunk_wall = self._stream.tell(), time.monotonic()

    @property
    def message_count(self) -> int:
        return self._count

    # -- closing
    def _metadata_yaml(self) -> str:
        base = os.path.basename(self.path)
        start = _INT64_MAX if self._start is None else self._start
        dur = 0 if self._start is None else self._end - self._start
        topics = [{"topic_metadata": {
                       "name": n, "type": d["type"], "serialization_format": "cdr",
                       "offered_qos_profiles": _yaml_list(d["qos"]),
                       "type_description_hash": d["hash"]},
                   "message_count": d["count"]}
                  for n, d in self._topics.items()]
        meta = {
            "version": ROSBAG2_METADATA_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": dur},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": self._count,
            "topics_with_message_count": topics,
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [base],
            "files": [{"path": base, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": dur}, "message_count": self._count}],
            "custom_data": dict(self._custom) if self._custom else None,
            "ros_distro": self._distro,
        }
        return Q.yaml_cpp_dump(meta)

    def close(self) -> None:
        """Finalise: last chunk, the final ``rosbag2`` metadata record, summary and footer."""
        if self._closed:
            return
        self._w.flush()
        self._w.add_metadata("rosbag2", {"serialized_metadata": self._metadata_yaml()})
        self._w.finish()
        self._stream.close()
        self._closed = True

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def __del__(self):
        # never finalise implicitly from the garbage collector; just release the descriptor
        try:
            self._stream.close()
        except Exception:  # noqa: BLE001
            pass


def _yaml_list(qos_yaml: str):
    """The parsed offered_qos_profiles sequence (metadata v9 stores it as a YAML sequence).
    Parsed once per distinct text (a copy each call): PyYAML takes ~1.5 ms per topic, ~20 ms
    of every bag's close, which a campaign worker writing hundreds of bags pays each time."""
    import copy
    return copy.deepcopy(_yaml_list_parsed(qos_yaml))


@lru_cache(maxsize=256)
def _yaml_list_parsed(qos_yaml: str):
    import yaml
    return yaml.safe_load(qos_yaml) or []


# --------------------------------------------------------------------------- reading
def _records(path: str):
    """(schemas, channels) dicts filled as records stream by; yields Message records.

    Stops quietly at a truncated/corrupt tail (a writer killed mid-file); ``state['complete']``
    tells whether the footer was reached."""
    state = {"schemas": {}, "channels": {}, "metadata": [], "complete": False,
             "error": None}

    def gen():
        with open(path, "rb") as fh:
            reader = StreamReader(fh, record_size_limit=1 << 31)
            it = reader.records
            while True:
                try:
                    rec = next(it)
                except StopIteration:
                    state["complete"] = True
                    return
                except (McapError, EOFError, ValueError, OSError, IndexError,
                        UnicodeDecodeError, MemoryError, __import__("struct").error) as exc:
                    state["error"] = f"{type(exc).__name__}: {exc}"
                    return
                if isinstance(rec, Schema):
                    state["schemas"][rec.id] = rec
                elif isinstance(rec, Channel):
                    state["channels"][rec.id] = rec
                elif isinstance(rec, Message):
                    yield rec
                elif type(rec).__name__ == "Metadata":
                    state["metadata"].append(rec)
    return state, gen()


def read_raw(path: str, topics=None, info: dict | None = None) -> Iterator[tuple[str, str, int, int, bytes]]:
    """Yield (topic, type 'pkg/msg/Name', log_time_ns, publish_time_ns, cdr bytes) in file order.
    Works on finalised and unfinalised (crashed) files.  ``info`` (a dict), once the iteration
    is over, holds ``complete`` (the footer was reached) and ``error`` (why reading stopped)."""
    want = None if topics is None else set(topics)
    state, gen = _records(path)
    for m in gen:
        ch = state["channels"].get(m.channel_id)
        if ch is None:
            continue
        if want is not None and ch.topic not in want:
            continue
        sc = state["schemas"].get(ch.schema_id)
        yield ch.topic, (sc.name if sc else ""), m.log_time, m.publish_time, m.data
    if info is not None:
        info.update(complete=state["complete"], error=state["error"])


def read_messages(path: str, topics=None) -> Iterator[tuple[str, int, object]]:
    """Yield (topic, log_time_ns, rclpy message) in file order (finalised or not)."""
    for topic, tstr, log_t, _pub_t, data in read_raw(path, topics):
        yield topic, log_t, deserialize_message(data, msg_class(tstr))


def recover(path_in: str, path_out: str, chunk_size: int = DEFAULT_CHUNK_SIZE) -> dict:
    """Rewrite a possibly unfinalised MCAP (writer killed) as a finalised bag.

    Keeps every complete message with its channel (topic, type, QoS and hash metadata) and times.
    Returns {messages, topics, complete (the input had its footer), error (why reading stopped)}.
    """
    if os.path.abspath(path_in) == os.path.abspath(path_out):
        raise ValueError("recover() needs a different output path")
    state, gen = _records(path_in)
    n = 0
    with BagWriter(path_out, chunk_size=chunk_size, max_chunk_interval_s=1e9) as w:
        for m in gen:
            ch = state["channels"].get(m.channel_id)
            if ch is None:
                continue
            if ch.topic not in w._channels:
                sc = state["schemas"].get(ch.schema_id)
                w.add_topic(ch.topic, sc.name,
                            offered_qos_yaml=ch.metadata.get("offered_qos_profiles", ""),
                            topic_type_hash=ch.metadata.get("topic_type_hash", ""),
                            schema_text=sc.data.decode("utf-8") if sc else "")
            w.write(ch.topic, m.data, m.log_time, m.publish_time)
            n += 1
    return {"messages": n, "topics": sorted(w._topics), "complete": state["complete"],
            "error": state["error"]}


# --------------------------------------------------------------------------- checks
MCAP_MAGIC = b"\x89MCAP0\r\n"


class BagError(ValueError):
    """A file that is no bag at all: empty, or not MCAP (one line naming the file)."""


def check_bag(path: str) -> bool:
    """True for a finalised MCAP file (magic at both ends), False for one cut short (a writer
    killed mid-file: readable up to its last complete chunk with :func:`read_raw`, finalised by
    :func:`recover`); :class:`BagError` for an empty file or one that is not MCAP."""
    size = os.path.getsize(path)
    if size == 0:
        raise BagError(f"{path}: empty file, not an MCAP bag")
    with open(path, "rb") as fh:
        if fh.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise BagError(f"{path}: not an MCAP file (no MCAP magic at its start)")
        if size < 2 * len(MCAP_MAGIC):
            return False
        fh.seek(-len(MCAP_MAGIC), os.SEEK_END)
        return fh.read(len(MCAP_MAGIC)) == MCAP_MAGIC


def stream_extent(path: str) -> tuple[int, float | None]:
    """(messages, seconds of log time they span) readable in ``path``, finalised or not."""
    n, lo, hi = 0, None, None
    for _t, _ty, lt, _pt, _d in read_raw(path):
        n += 1
        lo = lt if lo is None or lt < lo else lo
        hi = lt if hi is None or lt > hi else hi
    return n, (None if lo is None else (hi - lo) / 1e9)


def truncated_warning(path: str, n: int, span_s: float | None) -> str:
    """The one line said when a bag cut short is read."""
    got = f"{n} messages" + (f" over {span_s:.3f} s" if span_s is not None else "")
    return (f"warning: {path} is not finalised (cut short, e.g. its recorder was killed): read "
            f"{got}, up to its last complete chunk; finalise a copy with: python -c \"from "
            f"tow_msgs_py.bag import recover; recover('{path}', 'recovered.mcap')\"")

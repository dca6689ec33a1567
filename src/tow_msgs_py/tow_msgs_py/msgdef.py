"""CDR layouts derived from the installed message definitions (rosidl introspection).

The fast codecs (:mod:`tow_msgs_py.fastcdr`, :mod:`tow_msgs_py.fastcdr_decode`, and through the
encoders :mod:`tow_msgs_py.fastcdr_block`) do not write byte layouts by hand: they ask this
module, which reads each type's fields from the generated message class (``SLOT_TYPES`` and
``get_fields_and_field_types()``, the rosidl definitions the RMW's type support is generated
from) and lays them out by the plain-CDR (XCDR1) rules: each primitive aligned to its size
(counted from the byte after the 4-byte encapsulation header), strings as uint32 length (with the
NUL) + bytes + NUL, sequences as uint32 count + elements, nested messages inline.  What stays
hand-written in the codecs is only the meaning of the values (frame maps, quaternion steps).

* :func:`fields` - a type's fields as :class:`Field` rows;
* :class:`Template` - an encoder for messages whose strings and sequence lengths are fixed
  (given): a generated ``pack(*values)`` that fills in the varying leaves in declaration order,
  and the byte offset of every leaf;
* :func:`reader` - a generated decoder of any type: ``read(data) -> tuple`` of the leaves in
  declaration order (nested messages flattened, sequences of messages as lists of such tuples),
  for little- and big-endian plain CDR.

Every layout is checked byte for byte against ``rclpy.serialization`` through the codecs'
tests (tests/test_fastcdr*.py) and directly in tests/test_msgdef.py.
Not a core (imports the ROS message packages; no rclpy).
"""
from __future__ import annotations

import importlib
import struct
from array import array
from dataclasses import dataclass
from functools import lru_cache

__all__ = ["Field", "fields", "Template", "reader", "leaf_paths", "fixed_size", "viewer"]

#: rosidl basic types -> struct codes
_PRIM = {"boolean": "?", "octet": "c", "char": "B", "uint8": "B", "int8": "b", "int16": "h",
         "uint16": "H", "int32": "i", "uint32": "I", "int64": "q", "uint64": "Q", "float": "f",
         "double": "d"}


@dataclass(frozen=True)
class Field:
    """One field of a message type.  ``kind``: 'prim', 'string', 'msg', 'array', 'seq';
    for arrays/sequences ``elem`` is 'prim', 'string' or 'msg' and ``n`` the array size; ``code``
    the struct code of a primitive (element); ``type`` the 'pkg/msg/Name' of a message (element)."""

    name: str
    kind: str
    code: str = ""
    elem: str = ""
    n: int = 0
    type: str = ""


def _cls(type_str: str):
    pkg, sub, name = type_str.split("/")
    return getattr(importlib.import_module(f"{pkg}.{sub}"), name)


def _leaf(t) -> tuple[str, str, str]:
    """(elem kind, struct code, message type) of a rosidl type that is not an array/sequence."""
    kind = type(t).__name__
    if kind == "BasicType":
        return "prim", _PRIM[t.typename], ""
    if kind in ("UnboundedString", "BoundedString", "UnboundedWString", "BoundedWString"):
        if "W" in kind:
            raise NotImplementedError("wstring fields")
        return "string", "", ""
    if kind == "NamespacedType":
        return "msg", "", "/".join(t.namespaces + [t.name])
    raise NotImplementedError(f"rosidl type {kind}")


@lru_cache(maxsize=None)
def fields(type_str: str) -> tuple[Field, ...]:
    """The fields of ``pkg/msg/Name`` in declaration order (from the message class)."""
    cls = _cls(type_str)
    out = []
    for name, t in zip(cls.get_fields_and_field_types(), cls.SLOT_TYPES):
        kind = type(t).__name__
        if kind == "Array":
            elem, code, mt = _leaf(t.value_type)
            out.append(Field(name, "array", code, elem, int(t.size), mt))
        elif kind in ("UnboundedSequence", "BoundedSequence"):
            elem, code, mt = _leaf(t.value_type)
            out.append(Field(name, "seq", code, elem, 0, mt))
        else:
            elem, code, mt = _leaf(t)
            out.append(Field(name, elem, code, "", 0, mt))
    return tuple(out)


def leaf_paths(type_str: str, prefix: str = "") -> list[str]:
    """Dotted paths of the fields of ``type_str`` that are not messages (nested ones expanded;
    an array/sequence is one path)."""
    out = []
    for f in fields(type_str):
        p = prefix + f.name
        if f.kind == "msg":
            out += leaf_paths(f.type, p + ".")
        else:
            out.append(p)
    return out


def _size(code: str) -> int:
    return struct.calcsize(code)


def _under(path: str, prefixes) -> bool:
    return any(path == v or path.startswith(v + ".") or path.startswith(v + "[") for v in prefixes)


def _str_bytes(s: str) -> bytes:
    b = str(s).encode("utf-8")
    i = b.find(b"\0")
    return b if i < 0 else b[:i]


def _first_align(type_str: str) -> int:
    """Alignment of the first primitive of a message (its start is aligned to it)."""
    for f in fields(type_str):
        if f.kind == "msg":
            return _first_align(f.type)
        if f.kind in ("string", "seq") or (f.kind == "array" and f.elem == "string"):
            return 4
        if f.kind == "array" and f.elem == "msg":
            return _first_align(f.type)
        return _size(f.code)
    return 1


# --------------------------------------------------------------------------- encoder templates
class Template:
    """Encoder of one message layout with its strings and sequence lengths fixed.

    ``consts``: {path: value} - strings (``'header.frame_id'``), sequences of strings, the
    values of constant leaves (default 0 / '' / empty), and for a *varying* sequence its length
    (an int); paths of sequence-of-message elements use ``'<seq>[].'``.  ``vary``: path
    prefixes whose primitive leaves are arguments of :meth:`pack`, in declaration order (a
    varying primitive array: one argument per element).  ``raw``: paths of arrays (or sequences
    of messages, with their length in ``consts``) given as one bytes argument each, exactly as
    they go on the wire.  ``header``: start with the encapsulation ``00 01 00 00``; else
    ``start`` is the offset (mod 8) of the first byte.

    ``pack(*args) -> bytes``; ``offset(path)``: byte offset of a leaf in the packed bytes
    (encapsulation included); ``size``; ``nargs``."""

    def __init__(self, type_str: str, consts: dict | None = None, vary=(), raw=(), start: int = 0,
                 header: bool = True):
        self.type = type_str
        self._consts = dict(consts or {})
        self._vary = tuple(vary)
        self._raw = tuple(raw)
        self._used: set = set()
        self._items: list = []          # ('pad', n) | ('const', bytes) | ('arg', code) | ('raw', n)
        self._off = start % 8 if not header else 0
        self._base = self._off
        self.offsets: dict[str, int] = {}
        self._head = 4 if header else 0
        self._walk(type_str, "")
        unknown = set(self._consts) - self._used
        if unknown:
            raise KeyError(f"Template({type_str}): no such constant field(s) {sorted(unknown)}")
        self._compile(header)

    # -- layout
    def _align(self, n: int) -> None:
        pad = -self._off % n
        if pad:
            self._items.append(("pad", pad))
            self._off += pad

    def _const(self, b: bytes) -> None:
        self._items.append(("const", b))
        self._off += len(b)

    def _get(self, path: str, default):
        if path in self._consts:
            self._used.add(path)
            return self._consts[path]
        return default

    def _prim(self, path: str, code: str, value=None) -> None:
        n = _size(code)
        self._align(n)
        self.offsets[path] = self._off - self._base + self._head
        if value is None and _under(path, self._vary):
            self._items.append(("arg", code))
            self._off += n
        else:
            v = self._get(path, 0) if value is None else value
            if code == "c" and not isinstance(v, bytes):
                v = bytes([int(v)])
            self._const(struct.pack("<" + code, v))

    def _string(self, s) -> None:
        data = _str_bytes(s)
        self._prim("", "I", len(data) + 1)
        self._const(data + b"\0")

    def _walk(self, type_str: str, prefix: str) -> None:
        for f in fields(type_str):
            p = prefix + f.name
            if f.kind == "prim":
                self._prim(p, f.code)
            elif f.kind == "string":
                self._string(self._get(p, ""))
            elif f.kind == "msg":
                self._walk(f.type, p + ".")
            elif f.kind == "array":
                self._array(p, f)
            else:
                self._seq(p, f)

    def _array(self, p: str, f: Field) -> None:
        if f.elem == "prim":
            n = _size(f.code)
            if p in self._raw:
                self._align(n)
                self.offsets[p] = self._off - self._base + self._head
                self._items.append(("raw", n * f.n))
                self._off += n * f.n
                return
            vals = self._get(p, None)
            for i in range(f.n):
                self._prim(f"{p}[{i}]", f.code, None if vals is None else vals[i])
            if f.n:
                self.offsets[p] = self.offsets[f"{p}[0]"]
        elif f.elem == "string":
            vals = self._get(p, [""] * f.n)
            for s in vals:
                self._string(s)
        else:
            for i in range(f.n):
                self._walk(f.type, f"{p}[{i}].")

    def _seq(self, p: str, f: Field) -> None:
        if f.elem == "string":
            vals = list(self._get(p, ()))
            self._prim("", "I", len(vals))
            for s in vals:
                self._string(s)
            return
        if f.elem == "prim":
            if p in self._raw or _under(p, self._vary):
                count = int(self._get(p, 0))
            else:
                vals = list(self._get(p, ()))
                count = len(vals)
            self._prim("", "I", count)
            if not count:
                return
            n = _size(f.code)
            self._align(n)
            self.offsets[p] = self._off - self._base + self._head
            if p in self._raw:
                self._items.append(("raw", n * count))
                self._off += n * count
            elif _under(p, self._vary):
                for _ in range(count):
                    self._items.append(("arg", f.code))
                    self._off += n
            else:
                for v in vals:
                    self._const(struct.pack("<" + f.code, v))
            return
        count = int(self._get(p, 0))                    # sequence of messages
        self._prim("", "I", count)
        if not count:
            return
        if p in self._raw:
            self._align(_first_align(f.type))
            self.offsets[p] = self._off - self._base + self._head
            self._items.append(("raw", None))           # the caller's bytes, any length
            self._raw_last = True
            return
        for _ in range(count):
            self._walk(f.type, f"{p}[].")

    # -- code
    def _compile(self, header: bool) -> None:
        fmt, parts, args, ns = ["<"], [], [], {}
        if header:
            self._items.insert(0, ("const", b"\x00\x01\x00\x00"))
        merged: list = []
        for it in self._items:                  # merge adjacent constants and pads
            if merged and it[0] in ("const", "pad") and merged[-1][0] in ("const", "pad"):
                a = merged[-1]
                ab = a[1] if a[0] == "const" else bytes(a[1])
                bb = it[1] if it[0] == "const" else bytes(it[1])
                merged[-1] = ("const", ab + bb)
            else:
                merged.append(it)
        tail_raw = False
        for i, it in enumerate(merged):
            if it[0] == "pad":
                fmt.append(f"{it[1]}x")
            elif it[0] == "const":
                name = f"_c{len(ns)}"
                ns[name] = it[1]
                fmt.append(f"{len(it[1])}s")
                parts.append(name)
            elif it[0] == "arg":
                a = f"a{len(args)}"
                args.append(a)
                fmt.append(it[1])
                parts.append(a)
            elif it[1] is None:                 # raw sequence of messages: appended as is
                if i != len(merged) - 1:
                    raise NotImplementedError("a raw sequence of messages must end the message")
                tail_raw = True
                args.append(f"a{len(args)}")
            else:
                a = f"a{len(args)}"
                args.append(a)
                fmt.append(f"{it[1]}s")
                parts.append(a)
        self.struct = struct.Struct("".join(fmt))
        self.size = self.struct.size
        self.nargs = len(args)
        ns["_p"] = self.struct.pack
        body = f"_p({', '.join(parts)})" + (f" + {args[-1]}" if tail_raw else "")
        src = f"def pack({', '.join(args)}):\n    return {body}\n"
        exec(compile(src, f"<Template {self.type}>", "exec"), ns)   # noqa: S102 - generated here
        self.pack = ns["pack"]

    def offset(self, path: str) -> int:
        """Byte offset of the leaf ``path`` in the packed bytes (encapsulation included)."""
        return self.offsets[path]


# --------------------------------------------------------------------------- readers
_ENDIAN = {1: "<", 0: ">"}


class _Gen:
    """Source generator of one reader: ``p`` is the absolute position (header at 0..3)."""

    def __init__(self, skip, raw=()):
        self.lines: list[str] = []
        self.ns: dict = {}
        self.n = 0
        self.skip = tuple(skip)
        self.raw = tuple(raw)

    def var(self, prefix="v") -> str:
        self.n += 1
        return f"{prefix}{self.n}"

    def const(self, value, prefix="_k") -> str:
        name = self.var(prefix)
        self.ns[name] = value
        return name

    def emit(self, ind: int, line: str) -> None:
        self.lines.append("    " * ind + line)


def _run_struct(e: str, codes: list, start_mod: int) -> struct.Struct:
    """Struct of consecutive fixed items (code, count, skipped) starting at offset start_mod (mod 8)
    relative to the CDR data."""
    fmt, off = [e], start_mod
    for code, count, skipped in codes:
        n = _size(code)
        pad = -off % n
        if pad:
            fmt.append(f"{pad}x")
            off += pad
        fmt.append(f"{n * count}x" if skipped else (f"{count}{code}" if count > 1 else code))
        off += n * count
    return struct.Struct("".join(fmt))


def _gen_fields(g: _Gen, type_str: str, prefix: str, ind: int, outs: list, e: str) -> None:
    """Emit code reading the fields of ``type_str`` at ``p``; appends the names of the values
    (in declaration order) to ``outs``."""
    run: list = []          # pending fixed items: (code, count, skipped, [names])

    def flush():
        if not run:
            return
        first = _size(run[0][0])
        codes = [(c, k, s) for c, k, s, _ in run]
        if first > 1:
            g.emit(ind, f"p += -(p - 4) % {first}")
        mods = sorted({m for m in range(8) if m % first == 0})
        names = [x for *_, ns in run for x in ns]
        target = ", ".join(names) + ("," if len(names) == 1 else "")
        st = g.var("s")
        if first == 8:      # aligned to 8: one layout
            g.ns[st] = _run_struct(e, codes, 0)
        else:
            table = g.const([_run_struct(e, codes, m) if m in mods else None for m in range(8)], "_R")
            g.emit(ind, f"{st} = {table}[(p - 4) & 7]")
        if names:
            g.emit(ind, f"{target} = {st}.unpack_from(data, p)")
        else:
            g.emit(ind, f"{st}.unpack_from(data, p)")
        g.emit(ind, f"p += {st}.size")
        run.clear()

    _gen_fields_inline(g, type_str, prefix, ind, outs, e, run, flush)
    flush()
    _resolve_after(g)


def _gen_fields_inline(g, type_str, prefix, ind, outs, e, run, flush):
    """The fields of ``type_str`` (a nested message's join the enclosing run: the layout is
    inline); fixed fields collect in ``run``, ``flush`` emits it before a dynamic field."""
    for f in fields(type_str):
        path = prefix + f.name
        skipped = _under(path, g.skip)
        if f.kind == "prim":
            v = g.var()
            run.append((f.code, 1, skipped, [] if skipped else [v]))
            if not skipped:
                outs.append(v)
        elif f.kind == "msg":
            _gen_fields_inline(g, f.type, path + ".", ind, outs, e, run, flush)
        elif f.kind == "array" and f.elem == "prim":
            if skipped:
                run.append((f.code, f.n, True, []))
            else:
                vs = [g.var() for _ in range(f.n)]
                run.append((f.code, f.n, False, vs))
                t = g.var("t")
                outs.append(t)
                g.lines.append(("__after_flush__", ind, f"{t} = ({', '.join(vs)},)"))
        else:
            flush()
            _resolve_after(g)
            v = g.var()
            _gen_dynamic(g, f, path, ind, v, e)
            if not skipped:
                outs.append(v)


def _resolve_after(g: _Gen) -> None:
    """Deferred tuple builds of array leaves go after the unpack that binds their names."""
    pending = [x for x in g.lines if isinstance(x, tuple)]
    if not pending:
        return
    g.lines = [x for x in g.lines if not isinstance(x, tuple)]
    for _tag, ind, line in pending:
        g.emit(ind, line)


def _gen_dynamic(g: _Gen, f: Field, path: str, ind: int, v: str, e: str) -> None:
    """Strings, sequences, arrays of strings/messages -> value named ``v``."""
    if f.kind == "string":
        g.emit(ind, f"{v}, p = _str(data, p, U)")
        return
    if f.kind == "array":
        if f.elem == "string":
            g.emit(ind, f"{v} = []")
            g.emit(ind, f"for _ in range({f.n}):")
            x = g.var()
            g.emit(ind + 1, f"{x}, p = _str(data, p, U)")
            g.emit(ind + 1, f"{v}.append({x})")
        else:
            g.emit(ind, f"{v} = []")
            g.emit(ind, f"for _ in range({f.n}):")
            sub: list = []
            _gen_fields(g, f.type, path + "[].", ind + 1, sub, e)
            g.emit(ind + 1, f"{v}.append(({', '.join(sub)}{',' if len(sub) == 1 else ''}))")
        return
    # sequences
    g.emit(ind, "p += -(p - 4) % 4")
    cnt = g.var("n")
    g.emit(ind, f"{cnt}, = U.unpack_from(data, p)")
    g.emit(ind, "p += 4")
    if f.elem == "string":
        g.emit(ind, f"{v} = []")
        g.emit(ind, f"for _ in range({cnt}):")
        x = g.var()
        g.emit(ind + 1, f"{x}, p = _str(data, p, U)")
        g.emit(ind + 1, f"{v}.append({x})")
    elif f.elem == "prim":
        n = _size(f.code)
        if n > 1:
            g.emit(ind, f"if {cnt}:")
            g.emit(ind + 1, f"p += -(p - 4) % {n}")
        if f.code == "d":
            g.emit(ind, f"{v}, p = _seqd(data, p, {cnt})")
        else:
            g.emit(ind, f"{v}, p = _seq(data, p, {cnt}, {f.code!r}, {n}, E)")
    elif path in g.raw:
        size = fixed_size(f.type)
        al = _first_align(f.type)
        g.emit(ind, f"if {cnt}:")
        g.emit(ind + 1, f"p += -(p - 4) % {al}")
        g.emit(ind, f"{v} = ({cnt}, p, {size})")
        g.emit(ind, f"p += {cnt} * {size}")
        g.emit(ind, "if p > len(data):")
        g.emit(ind + 1, "raise struct.error('sequence runs past the end of the buffer')")
    elif _flat_prims(f.type) and not any(_under(x, g.skip) for x in
                                         [f"{path}[].{q}" for q in leaf_paths(f.type)]):
        # elements of primitives only, nothing skipped: each element is one unpack
        codes = [(c, 1, False) for c in _flat_prims(f.type)]
        al = _size(codes[0][0])
        st = g.var("s")
        one = _run_struct(e, codes, 0)
        if (al == 8 or all(_size(c) == al for c, _, _ in codes)) and one.size % al == 0:
            # one layout whatever the start, elements back to back: align once
            g.ns[st] = one
            if al > 1:
                g.emit(ind, f"if {cnt}:")
                g.emit(ind + 1, f"p += -(p - 4) % {al}")
            g.emit(ind, f"{v} = []")
            g.emit(ind, f"for _ in range({cnt}):")
            g.emit(ind + 1, f"{v}.append({st}.unpack_from(data, p))")
            g.emit(ind + 1, f"p += {one.size}")
            return
        g.emit(ind, f"{v} = []")
        g.emit(ind, f"for _ in range({cnt}):")
        if al > 1:
            g.emit(ind + 1, f"p += -(p - 4) % {al}")
        if al == 8 or all(_size(c) == al for c, _, _ in codes):
            # one layout whatever the start: aligned to 8, or no padding inside the element
            g.ns[st] = one
        else:
            table = g.const([_run_struct(e, codes, m) for m in range(8)], "_R")
            g.emit(ind + 1, f"{st} = {table}[(p - 4) & 7]")
        g.emit(ind + 1, f"{v}.append({st}.unpack_from(data, p))")
        g.emit(ind + 1, f"p += {st}.size")
    else:
        g.emit(ind, f"{v} = []")
        g.emit(ind, f"for _ in range({cnt}):")
        sub = []
        _gen_fields(g, f.type, path + "[].", ind + 1, sub, e)
        g.emit(ind + 1, f"{v}.append(({', '.join(sub)}{',' if len(sub) == 1 else ''}))")


@lru_cache(maxsize=None)
def _flat_prims(type_str: str) -> tuple:
    """The struct codes of a message made only of primitives (nested messages expanded), or ()."""
    out = []
    for f in fields(type_str):
        if f.kind == "prim":
            out.append(f.code)
        elif f.kind == "msg":
            sub = _flat_prims(f.type)
            if not sub:
                return ()
            out += sub
        else:
            return ()
    return tuple(out)


def fixed_size(type_str: str) -> int:
    """Byte size of a message made of primitives and fixed primitive arrays only, all of one
    alignment (its elements then lie back to back in a sequence); ValueError otherwise."""
    codes = []

    def walk(t):
        for f in fields(t):
            if f.kind == "prim":
                codes.append((f.code, 1))
            elif f.kind == "msg":
                walk(f.type)
            elif f.kind == "array" and f.elem == "prim":
                codes.append((f.code, f.n))
            else:
                raise ValueError(f"{type_str}: not a fixed-size message ({f.name})")
    walk(type_str)
    sizes = {_size(c) for c, _ in codes}
    if len(sizes) != 1:
        raise ValueError(f"{type_str}: mixed alignments")
    return sum(_size(c) * n for c, n in codes)


def _str(data, p, U):
    """A CDR string at p (4-aligned first) as rclpy gives it: cut at the first NUL, UTF-8 with
    errors replaced."""
    p += -(p - 4) % 4
    n, = U.unpack_from(data, p)
    p += 4
    end = p + n
    if end > len(data):
        raise struct.error("string runs past the end of the buffer")
    raw = bytes(data[p:end])
    i = raw.find(b"\0")
    return (raw if i < 0 else raw[:i]).decode("utf-8", "replace"), end


def _seqd_le(data, p, n):
    """A sequence<double> of n elements at p (aligned), little endian: (array('d'), end)."""
    end = p + 8 * n
    if end > len(data):
        raise struct.error("sequence runs past the end of the buffer")
    return array("d", bytes(data[p:end])), end


def _seqd_be(data, p, n):
    a, end = _seqd_le(data, p, n)
    a.byteswap()
    return a, end


def _seq(data, p, n, code, size, E):
    """A primitive sequence of ``n`` elements at p (aligned): array('d') for doubles, else a
    list; (value, position after)."""
    end = p + size * n
    if end > len(data):
        raise struct.error("sequence runs past the end of the buffer")
    if code in "dfiIqQhHbB":
        a = array(code, bytes(data[p:end]))
        if E == ">":
            a.byteswap()
        return a, end
    return list(struct.unpack_from(E + f"{n}{code}", data, p)), end


@lru_cache(maxsize=None)
def reader(type_str: str, skip: tuple = (), raw: tuple = ()) -> callable:
    """``read(data) -> tuple``: the leaves of a serialized ``type_str`` (plain CDR, either byte
    order; the encapsulation is checked by the caller) in declaration order; nested messages
    flattened, fixed arrays as tuples, sequences of primitives as ``array.array`` (doubles:
    'd'), sequences of strings as lists, sequences/arrays of messages as lists of tuples.
    ``skip``: path prefixes not returned (their bytes are stepped over); ``raw``: sequences of
    fixed-size messages (:func:`fixed_size`) returned as (count, position of the first element,
    element size) for the caller to read (e.g. with numpy)."""
    out = {}
    for flag, e in _ENDIAN.items():
        g = _Gen(skip, raw)
        outs: list = []
        _gen_fields(g, type_str, "", 1, outs, e)
        g.ns.update(U=struct.Struct(e + "I"), E=e, _str=_str, _seq=_seq, struct=struct,
                    _seqd=_seqd_le if e == "<" else _seqd_be)
        body = "\n".join(g.lines)
        ret = ", ".join(outs) + ("," if len(outs) == 1 else "")
        # every helper bound as a default argument: local lookups in the generated code
        binds = "".join(f", {k}={k}" for k in g.ns)
        src = f"def read(data{binds}):\n    p = 4\n{body}\n    return ({ret})\n"
        exec(compile(src, f"<reader {type_str} {e}>", "exec"), g.ns)   # noqa: S102
        out[flag] = g.ns["read"]
    le, be = out[1], out[0]

    def read(data):
        return le(data) if data[1] == 1 else be(data)
    read.le, read.be = le, be
    return read


# --------------------------------------------------------------------------- views
@lru_cache(maxsize=None)
def viewer(type_str: str, view_cls):
    """``build(values) -> view_cls`` object with the field names of the rclpy message, from the
    tuple of :func:`reader` (no skip/raw): fixed primitive arrays as numpy arrays, everything
    else as the reader gives it.  Generated code (one expression per type)."""
    import numpy as np
    ns = {"V": view_cls, "A": np.array}

    def expr(t: str, base: str, start: int) -> tuple[str, int]:
        parts, i = [], start
        for f in fields(t):
            if f.kind == "msg":
                e, i = expr(f.type, base, i)
            elif f.kind == "array" and f.elem == "prim":
                e, i = f"A({base}[{i}])", i + 1
            elif f.kind in ("array", "seq") and f.elem == "msg":
                name = f"_b{len(ns)}"
                ns[name] = viewer(f.type, view_cls)
                e, i = f"[{name}(x) for x in {base}[{i}]]", i + 1
            else:
                e, i = f"{base}[{i}]", i + 1
            parts.append(f"{f.name}={e}")
        return f"V({', '.join(parts)})", i

    body, _n = expr(type_str, "v", 0)
    exec(compile(f"def build(v):\n    return {body}\n", f"<viewer {type_str}>", "exec"), ns)  # noqa: S102
    return ns["build"]


@lru_cache(maxsize=None)
def fields_flat(type_str: str) -> tuple:
    """The reader's value slots of ``type_str`` (nested messages expanded)."""
    out = []
    for f in fields(type_str):
        if f.kind == "msg":
            out += [f"{f.name}.{x}" for x in fields_flat(f.type)]
        else:
            out.append(f.name)
    return tuple(out)

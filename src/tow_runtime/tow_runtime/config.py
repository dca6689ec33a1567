"""Typed, validated YAML configuration shared by every tow-sil package (the config engine).

Pure (no ROS): the cores of tow_sim and tow_autopilot build their sections with it.  Public API:
:class:`ConfigError`, :func:`spec` (field metadata), :func:`load_yaml_tree` -> :class:`Tree`,
:func:`apply_overrides`, :func:`split_key`, :func:`build_section`, :func:`build`,
:func:`load_config`, :func:`resolve_path`, :func:`to_dict`, :func:`assumptions`.

Rules (developers' guide, "Config"):
  * every section is a frozen dataclass whose field names carry the unit (``length_m``,
    ``rate_hz``...) or whose ``doc`` metadata gives it;
  * unknown keys, wrong types, NaN/inf and out-of-range values raise :class:`ConfigError`
    whose one-line message names the file, the dotted key and the value;
  * physical data have no defaults: a field without a default is required.  Fields that do
    have a default are options (integrator choice, output rates, ...), never physics;
  * a value that is an assumption (not in the paper) says so in its ``assumption`` metadata,
    which ``tow-sil ... --explain`` style tools and the docs can list.

Files may include other files: a mapping holding ``include: relative/path.yaml`` is the
included mapping with the other keys of that mapping merged over it (recursively).
``--set dotted.key=value`` overrides are parsed as YAML scalars and validated the same way.
"""
from __future__ import annotations

import math
import os
import re
import types
import typing
from dataclasses import MISSING, field, fields, is_dataclass
from typing import Any, Literal, get_args, get_origin

import yaml

__all__ = [
    "ConfigError",
    "spec",
    "load_yaml_tree",
    "apply_overrides",
    "split_key",
    "build",
    "build_section",
    "Tree",
    "load_config",
    "to_dict",
    "assumptions",
    "yaml_load",
]

# libyaml's parser (PyYAML's C binding, in every PyYAML wheel) with PyYAML's own safe resolver and
# constructor: the same Python objects as yaml.safe_load (every shipped YAML file compared), ~10x
# faster to parse (~25 ms of a `tow-sil run` start-up; docs/performance.md, "Start-up").
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def yaml_load(stream: Any) -> Any:
    """``yaml.safe_load`` of a string or file, through libyaml when PyYAML has it."""
    return yaml.load(stream, Loader=_LOADER)


class ConfigError(ValueError):
    """A configuration error: ``str(err)`` is one line naming file, key and value."""

    def __init__(self, file: str, key: str, problem: str, value: Any = MISSING):
        self.file, self.key, self.problem, self.value = file, key, problem, value
        msg = f"{file}: {key}: {problem}"
        if value is not MISSING:
            msg += f" (got {value!r})"
        super().__init__(msg)


def spec(default: Any = MISSING, *, doc: str = "", gt: float | None = None,
         ge: float | None = None, lt: float | None = None, le: float | None = None,
         length: int | None = None, min_length: int | None = None,
         assumption: str | None = None, default_factory: Any = MISSING):
    """A dataclass field with validation metadata.

    ``assumption`` marks a value the paper does not give; its text is the reason for the value.
    """
    md = dict(doc=doc, gt=gt, ge=ge, lt=lt, le=le, length=length, min_length=min_length,
              assumption=assumption)
    if default_factory is not MISSING:
        return field(default_factory=default_factory, metadata=md)
    if default is MISSING:
        return field(metadata=md)
    return field(default=default, metadata=md)


# --------------------------------------------------------------------------- loading
class Tree:
    """A merged mapping plus the file each dotted key came from."""

    def __init__(self, data: dict, origins: dict[str, str], root_file: str):
        self.data = data
        self.origins = origins
        self.root_file = root_file

    def origin(self, key: str) -> str:
        """The file (or ``--set``) the value at dotted ``key`` came from: the key's own entry or
        that of the nearest enclosing section or list (``a.b[2].c`` -> ``a.b[2]`` -> ``a.b``
        -> ``a``)."""
        k = key
        while k:
            if k in self.origins:
                return self.origins[k]
            k = re.sub(r"(\.[^.\[\]]*|\[\d+\])$", "", k) if re.search(r"(\.|\[\d+\])", k) else ""
        return self.root_file


def _read_yaml(path: str, key_prefix: str, origins: dict, stack: tuple) -> Any:
    if path in stack:
        raise ConfigError(path, key_prefix or "<root>", "include cycle")
    where_from = stack[-1] if stack else path
    if os.path.isdir(path):
        raise ConfigError(where_from, key_prefix or "<root>", "is a directory, not a YAML file",
                          path)
    try:
        with open(path, "r", encoding="utf-8") as fh:
            data = yaml_load(fh)
    except FileNotFoundError:
        raise ConfigError(where_from, key_prefix or "<root>", "file not found", path) from None
    except UnicodeDecodeError as exc:
        raise ConfigError(path, "<file>", f"not a UTF-8 text file (byte {exc.start}: "
                          f"{exc.reason})") from None
    except RecursionError:
        raise ConfigError(path, "<parse>", "YAML nested too deeply") from None
    except OSError as exc:
        raise ConfigError(where_from, key_prefix or "<root>",
                          f"cannot read: {exc.strerror or exc}", path) from None
    except yaml.YAMLError as exc:
        if "maximum nesting depth" in str(getattr(exc, "problem", "")):   # libyaml's own limit
            raise ConfigError(path, "<parse>", "YAML nested too deeply") from None
        line = getattr(getattr(exc, "problem_mark", None), "line", None)
        where = f"line {line + 1}" if line is not None else "<parse>"
        raise ConfigError(path, where, f"invalid YAML: {getattr(exc, 'problem', exc)}") from None
    if data is None:
        data = {}
    try:
        return _resolve(data, path, key_prefix, origins, stack + (path,))
    except RecursionError:
        raise ConfigError(path, "<parse>", "YAML nested too deeply") from None


def _resolve(node: Any, file: str, prefix: str, origins: dict, stack: tuple) -> Any:
    if isinstance(node, dict):
        out: dict = {}
        if "include" in node:
            inc = node["include"]
            if not isinstance(inc, str):
                raise ConfigError(file, _join(prefix, "include"), "must be a file path", inc)
            inc_path = inc if os.path.isabs(inc) else os.path.join(os.path.dirname(file), inc)
            included = _read_yaml(os.path.normpath(inc_path), prefix, origins, stack)
            if not isinstance(included, dict):
                raise ConfigError(inc_path, prefix or "<root>", "included file must hold a mapping")
            out.update(included)
        for k, v in node.items():
            if k == "include":
                continue
            if not isinstance(k, str):
                raise ConfigError(file, _join(prefix, str(k)), "keys must be strings", k)
            key = _join(prefix, k)
            v = _resolve(v, file, key, origins, stack)
            if isinstance(v, dict) and isinstance(out.get(k), dict):
                out[k] = _deep_merge(out[k], v)
            else:
                out[k] = v
            _mark(origins, key, v, file)
        return out
    if isinstance(node, list):
        return [_resolve(v, file, f"{prefix}[{i}]", origins, stack) for i, v in enumerate(node)]
    return node


def _mark(origins: dict, key: str, v: Any, file: str) -> None:
    origins[key] = file


def _deep_merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = v
    return out


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def load_yaml_tree(path: str) -> Tree:
    origins: dict[str, str] = {}
    data = _read_yaml(os.path.normpath(path), "", origins, ())
    if not isinstance(data, dict):
        raise ConfigError(path, "<root>", "top level must be a mapping")
    return Tree(data, origins, path)


_PART = re.compile(r"^([^\[\]]+)((?:\[\d+\])*)$")


def split_key(key: str) -> list:
    """``'a.b[1].c'`` -> ``['a', 'b', 1, 'c']``; ConfigError ('--set') for a malformed key."""
    out: list = []
    for p in key.split("."):
        m = _PART.match(p.strip()) if p.strip() else None
        if not m:
            raise ConfigError("--set", key, "malformed key (dotted names, list elements as name[i])")
        out.append(m.group(1))
        out.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    return out


def apply_overrides(tree: Tree, overrides: list[str] | None) -> Tree:
    """Apply ``dotted.key=value`` strings (value parsed as YAML) to the tree.

    A list element is addressed as ``name[i]`` (``flow.wind_ned_mps[1]=3.0``,
    ``autopilot.mission[1].t_s=2.5``); the list must exist (in the file or an earlier override)
    and hold element i."""
    for item in overrides or []:
        if "=" not in item:
            raise ConfigError("--set", item, "expected dotted.key=value")
        key, _, raw = item.partition("=")
        key = key.strip()
        if not key or any(not p for p in key.split(".")):
            raise ConfigError("--set", key or item, "empty key")
        parts = split_key(key)
        try:
            value = yaml_load(raw) if raw.strip() != "" else ""
        except RecursionError:
            raise ConfigError("--set", key, "value nested too deeply") from None
        except yaml.YAMLError as exc:
            if "maximum nesting depth" in str(getattr(exc, "problem", "")):
                raise ConfigError("--set", key, "value nested too deeply") from None
            raise ConfigError("--set", key, "value is not valid YAML", raw) from None
        node = tree.data
        for j, p in enumerate(parts[:-1]):
            if isinstance(p, int):
                if not isinstance(node, list) or p >= len(node):
                    raise ConfigError("--set", key, f"no list element [{p}] there")
                nxt = node[p]
            else:
                if not isinstance(node, dict):
                    raise ConfigError("--set", key, f"'{parts[j - 1]}' is not a section")
                nxt = node.get(p)
                if nxt is None:
                    if isinstance(parts[j + 1], int):
                        raise ConfigError("--set", key, f"'{p}' is not a list")
                    nxt = {}
                    node[p] = nxt
                    # a section made by --set: an error about it names --set, not the file
                    tree.origins[".".join(str(x) for x in parts[:j + 1])] = "--set"
            if isinstance(parts[j + 1], int) and not isinstance(nxt, list):
                raise ConfigError("--set", key, f"'{p}' is not a list")
            if not isinstance(nxt, (dict, list)):
                raise ConfigError("--set", key, f"'{p}' is not a section")
            node = nxt
        last = parts[-1]
        if isinstance(last, int):
            if not isinstance(node, list):
                raise ConfigError("--set", key, "not a list")
            if last >= len(node):
                raise ConfigError("--set", key, f"list has {len(node)} elements, no [{last}]")
            node[last] = value
        else:
            if not isinstance(node, dict):
                raise ConfigError("--set", key, "not a section")
            node[last] = value
        # the value replaces the whole subtree: its keys come from --set now, not from the file
        # that held the old subtree (an error inside an overridden list names --set)
        for k in [k for k in tree.origins if k.startswith((key + ".", key + "["))]:
            del tree.origins[k]
        tree.origins[key] = "--set"
    return tree


# --------------------------------------------------------------------------- building
def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", None) or str(tp).replace("typing.", "")


def _check_range(val: float, f_md: dict, file: str, key: str) -> None:
    if f_md.get("gt") is not None and not val > f_md["gt"]:
        raise ConfigError(file, key, f"must be > {f_md['gt']}", val)
    if f_md.get("ge") is not None and not val >= f_md["ge"]:
        raise ConfigError(file, key, f"must be >= {f_md['ge']}", val)
    if f_md.get("lt") is not None and not val < f_md["lt"]:
        raise ConfigError(file, key, f"must be < {f_md['lt']}", val)
    if f_md.get("le") is not None and not val <= f_md["le"]:
        raise ConfigError(file, key, f"must be <= {f_md['le']}", val)


def _convert(tp: Any, value: Any, md: dict, tree: Tree, key: str) -> Any:
    file = tree.origin(key)
    origin = get_origin(tp)
    args = get_args(tp)
    # Optional / Union
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        non_none = [a for a in args if a is not type(None)]
        errs = []
        for a in non_none:
            try:
                return _convert(a, value, md, tree, key)
            except ConfigError as e:
                errs.append(e)
        raise errs[0]
    if origin is Literal:
        if value not in args:
            raise ConfigError(file, key, f"must be one of {list(args)}", value)
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            if isinstance(value, str):
                try:
                    value = float(value)
                except ValueError:
                    raise ConfigError(file, key, "must be a number", value) from None
            else:
                raise ConfigError(file, key, "must be a number", value)
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(file, key, "must be finite", value)
        _check_range(value, md, file, key)
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            else:
                raise ConfigError(file, key, "must be an integer", value)
        _check_range(value, md, file, key)
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(file, key, "must be true or false", value)
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(file, key, "must be a string", value)
        return value
    if origin in (tuple, list):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(file, key, "must be a list", value)
        if md.get("length") is not None and len(value) != md["length"]:
            raise ConfigError(file, key, f"must have {md['length']} elements", value)
        if md.get("min_length") is not None and len(value) < md["min_length"]:
            raise ConfigError(file, key, f"must have at least {md['min_length']} elements", value)
        elem = args[0] if args else Any
        elem_md = {k: v for k, v in md.items() if k not in ("length", "min_length")}
        out = [_convert(elem, v, elem_md, tree, f"{key}[{i}]") for i, v in enumerate(value)]
        return tuple(out)
    if is_dataclass(tp):
        return build_section(tp, value, tree, key)
    if tp is Any:
        return value
    raise ConfigError(file, key, f"unsupported type {_type_name(tp)}")


def build_section(cls: type, data: Any, tree: Tree, prefix: str) -> Any:
    """The dataclass ``cls`` from the mapping ``data`` found at dotted key ``prefix`` of
    ``tree`` (checked and converted like :func:`build`; errors name the file and the key)."""
    file = tree.origin(prefix) if prefix else tree.root_file
    if not isinstance(data, dict):
        raise ConfigError(file, prefix or "<root>", f"must be a mapping ({cls.__name__})", data)
    hints = typing.get_type_hints(cls)
    known = {f.name for f in fields(cls) if f.init}
    for k in data:
        if k not in known:
            kk = _join(prefix, k)
            raise ConfigError(tree.origin(kk), kk, f"unknown key (allowed: {', '.join(sorted(known))})",
                              data[k])
    kwargs = {}
    for f in fields(cls):
        if not f.init:
            continue
        key = _join(prefix, f.name)
        if f.name in data:
            kwargs[f.name] = _convert(hints[f.name], data[f.name], dict(f.metadata), tree, key)
        elif f.default is MISSING and f.default_factory is MISSING:
            raise ConfigError(file, key, "required key missing")
    obj = cls(**kwargs)
    check = getattr(obj, "validate", None)
    if callable(check):
        try:
            check()
        except ConfigError:
            raise
        except ValueError as exc:
            # validate() raises ValueError("subkey: problem (value)") for cross-field checks
            msg = str(exc)
            sub, _, rest = msg.partition(": ")
            kk = _join(prefix, sub) if rest else (prefix or "<root>")
            raise ConfigError(tree.origin(kk), kk, rest or msg) from None
    return obj


def build(cls: type, tree: Tree) -> Any:
    return build_section(cls, tree.data, tree, "")


def load_config(cls: type, path: str, overrides: list[str] | None = None) -> Any:
    """Load ``path`` into dataclass ``cls`` applying ``--set`` overrides."""
    tree = load_yaml_tree(path)
    apply_overrides(tree, overrides)
    return build(cls, tree)


def to_dict(obj: Any) -> Any:
    """A plain (YAML/JSON-able) dict of a config dataclass."""
    if is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_dict(v) for v in obj]
    return obj


def assumptions(cls_or_obj: Any, prefix: str = "") -> list[tuple[str, str]]:
    """List (dotted key, reason) of every field labelled as an assumption."""
    out = []
    cls = cls_or_obj if isinstance(cls_or_obj, type) else type(cls_or_obj)
    hints = typing.get_type_hints(cls)
    for f in fields(cls):
        key = _join(prefix, f.name)
        if f.metadata.get("assumption"):
            out.append((key, f.metadata["assumption"]))
        tp = hints[f.name]
        for cand in (tp, *get_args(tp)):
            if is_dataclass(cand):
                out.extend(assumptions(cand, key))
    return out


def resolve_path(tree: Tree, key: str, path: str, must_exist: bool = True, hint: str = "") -> str:
    """``path`` (the value of the dotted ``key``) made absolute: a relative path is relative to
    the file that names it (the working directory for a ``--set`` override).  ``must_exist``: a
    missing file raises :class:`ConfigError` naming that file, the key and the path (``hint``
    says how to make it)."""
    origin = tree.origin(key)
    p = path
    if not os.path.isabs(p) and origin != "--set":
        p = os.path.normpath(os.path.join(os.path.dirname(origin), p))
    if must_exist and not os.path.exists(p):
        raise ConfigError(origin, key, "file not found" + (f" ({hint})" if hint else ""), p)
    return p

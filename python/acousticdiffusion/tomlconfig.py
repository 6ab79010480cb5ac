"""Dataclass configs loaded from TOML, with errors that name the file, key and value.

Every config in the package is a frozen dataclass of plain fields. ``load(cls, path, section)``
reads one table of a TOML file into it; unknown keys and wrongly typed values are errors (never a
silent default), and missing keys keep the dataclass default.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

from acousticdiffusion.errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10 (e.g. JetPack 6 on a Jetson): the same parser, packaged as tomli
    import tomli as tomllib

T = TypeVar("T")


def _coerce(where: str, key: str, value: Any, kind: Any) -> Any:
    origin = typing.get_origin(kind)
    if kind is float or kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: `{key}` = {value!r} must be a number")
        return float(value)
    if kind is int or kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: `{key}` = {value!r} must be an integer")
        return value
    if kind is bool or kind == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: `{key}` = {value!r} must be true or false")
        return value
    if kind is str or kind == "str":
        if not isinstance(value, str):
            raise ConfigError(f"{where}: `{key}` = {value!r} must be a string")
        return value
    if origin is tuple:
        args = typing.get_args(kind)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where}: `{key}` = {value!r} must be an array")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(where, key, v, args[0]) for v in value)
        if len(value) != len(args):
            raise ConfigError(f"{where}: `{key}` = {value!r} must have {len(args)} entries")
        return tuple(_coerce(where, key, v, a) for v, a in zip(value, args))
    return value


def from_mapping(cls: type[T], data: Mapping[str, Any], where: str = "config") -> T:
    """Build dataclass ``cls`` from a mapping, rejecting unknown keys and wrong types."""
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {', '.join(map(repr, unknown))}; known: {', '.join(fields)}")
    kwargs = {}
    for key, value in data.items():
        kwargs[key] = _coerce(where, key, value, hints[key])
    return cls(**kwargs)  # type: ignore[call-arg]


def read_toml(path: str | Path) -> dict[str, Any]:
    """The parsed file; ConfigError (naming the file) when it is missing or not TOML."""
    path = Path(path)
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"config file not found: {path}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: invalid TOML: {exc}") from None


def load(cls: type[T], path: str | Path, section: str | None = None) -> T:
    """Read ``[section]`` (or the whole file) of a TOML file into dataclass ``cls``."""
    doc = read_toml(path)
    where = f"{path}"
    if section is not None:
        if section not in doc:
            return cls()  # type: ignore[call-arg]
        doc = doc[section]
        where = f"{path} [{section}]"
        if not isinstance(doc, dict):
            raise ConfigError(f"{where}: must be a table")
    return from_mapping(cls, doc, where)


def load_tables(cls: type[T], path: str | Path) -> T:
    """A dataclass of dataclasses, one TOML table per field (missing tables keep their defaults)."""
    kinds = {f.name: f.default.__class__ for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    doc = read_toml(path)
    unknown = sorted(set(doc) - set(kinds))
    if unknown:
        raise ConfigError(f"{path}: unknown table(s) {unknown}; known: {sorted(kinds)}")
    return cls(**{name: load(kind, path, name) for name, kind in kinds.items()})


def check_numbers(table: str, obj: object, *names: str, strict: bool = True) -> None:
    """Each named field of ``obj`` is a finite number ``> 0`` (``strict``) or ``>= 0``; else a
    :class:`ConfigError` naming ``[table]``, the key and its value."""
    for name in names:
        v = getattr(obj, name)
        ok = not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v) and (v > 0 if strict else v >= 0)
        if not ok:
            raise ConfigError(f"[{table}] `{name}` = {v!r}: must be a finite number {'>' if strict else '>='} 0")


def check_int(table: str, obj: object, name: str, lo: int, hi: int | None = None, note: str = "") -> None:
    """Field ``name`` of ``obj`` is an integer in ``lo..hi`` (no upper bound when ``hi`` is None);
    ``note`` explains the range in the error."""
    v = getattr(obj, name)
    if isinstance(v, bool) or not isinstance(v, int) or v < lo or (hi is not None and v > hi):
        span = f"in {lo}..{hi}" if hi is not None else f">= {lo}"
        raise ConfigError(f"[{table}] `{name}` = {v!r}: must be an integer {span}{f' ({note})' if note else ''}")


def to_toml(obj: Any, section: str | None = None) -> str:
    """Render a flat dataclass as TOML (floats written so that they read back identically)."""
    lines = [f"[{section}]"] if section else []
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if isinstance(v, bool):
            s = "true" if v else "false"
        elif isinstance(v, float):
            s = "inf" if math.isinf(v) and v > 0 else repr(v)
        elif isinstance(v, (int,)):
            s = str(v)
        elif isinstance(v, str):
            s = '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        elif isinstance(v, tuple):
            s = "[" + ", ".join(repr(x) for x in v) + "]"
        else:
            raise TypeError(f"cannot write {f.name}={v!r} as TOML")
        lines.append(f"{f.name} = {s}")
    return "\n".join(lines) + "\n"

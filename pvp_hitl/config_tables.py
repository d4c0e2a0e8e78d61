"""TOML tables into checked dataclasses: the reader behind :meth:`pvp_hitl.config.RunConfig.from_dict`.

Knows no particular config: a dataclass whose fields hold TOML values, some of them tables of other
dataclasses (``tables``: key -> class). Every unknown key of every table is listed in one error, each with
its closest known key; each value is checked against its field's annotation (ints pass for floats, bools
only for bools, no NaN or infinity); :func:`set_key` sets a dotted key (sweeps and CLI overrides).
Imports nothing of ``pvp_hitl``, like :mod:`pvp_hitl.config` (docs/design.md, "Import rules").
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Mapping
from typing import Any

__all__ = ["build", "check_types", "drop_none", "set_key", "unknown_keys"]


def drop_none(d: dict[str, Any]) -> dict[str, Any]:
    """``d`` without its None values, at every level (TOML has no null)."""
    return {k: drop_none(v) if isinstance(v, dict) else v for k, v in d.items() if v is not None}


def unknown_keys(cls: type, data: dict[str, Any], prefix: str = "",
                 tables: Mapping[str, type] | None = None) -> list[tuple[str, type, str, str | None]]:
    """Every key of ``data`` (and of its ``tables``) that ``cls`` does not know: (table, the table's class, dotted
    key, closest known key); the table is "" at the top."""
    known = [f.name for f in dataclasses.fields(cls)]
    found: list[tuple[str, type, str, str | None]] = []
    for key, value in data.items():
        if key not in known:
            close = difflib.get_close_matches(str(key), known, n=1)
            found.append((prefix.rstrip("."), cls, f"{prefix}{key}", f"{prefix}{close[0]}" if close else None))
        elif tables and key in tables and isinstance(value, dict):
            found += unknown_keys(tables[key], value, f"{prefix}{key}.")
    return found


def build(cls: type, data: dict[str, Any], prefix: str = "", tables: Mapping[str, type] | None = None) -> Any:
    """The dataclass ``cls`` from ``data``, whose keys named in ``tables`` hold the tables of those classes.

    A ValueError lists every unknown key of every table at once (each with its closest known key and the table's
    known keys), or names the first key whose value has the wrong type (:func:`check_types`)."""
    tables = tables or {}
    unknown = unknown_keys(cls, data, prefix, tables)  # every table's in one message, each with a close match
    if unknown:
        keys = ", ".join(key + (f" (did you mean {close}?)" if close else "") for _, _, key, close in unknown)
        listed = "; ".join((f"known in [{t}]: " if t else "known at the top: ")
                           + ", ".join(f.name for f in dataclasses.fields(table_cls))
                           for t, table_cls in {t: c for t, c, _, _ in unknown}.items())
        raise ValueError(f"unknown config key(s): {keys}; {listed}")
    kwargs = {}
    for name, value in data.items():
        sub = tables.get(name)
        if sub is not None and not isinstance(value, dict):
            raise ValueError(f"config key {prefix}{name} must be a table of {sub.__name__} keys, got {value!r}")
        kwargs[name] = build(sub, value, f"{prefix}{name}.") if sub else value
    obj = cls(**kwargs)
    check_types(obj, prefix)
    return obj


def _is(value: Any, kind: str) -> bool:
    if kind == "None":
        return value is None
    if kind == "bool":
        return isinstance(value, bool)
    if kind == "int":
        return isinstance(value, int) and not isinstance(value, bool)
    if kind == "float":
        return isinstance(value, int | float) and not isinstance(value, bool)
    if kind == "str":
        return isinstance(value, str)
    if kind.startswith("dict["):
        return isinstance(value, dict) and all(isinstance(k, str) for k in value)
    if kind.startswith("list["):
        return isinstance(value, list) and all(_is(v, kind[5:-1]) for v in value)
    raise TypeError(f"no check for the annotation {kind!r}")


def check_types(obj: Any, prefix: str = "") -> None:
    """Raise ValueError naming the key unless every field of the dataclass ``obj`` (nested ones too)
    holds a value of its annotated type (ints are accepted for floats, bools only for bools)."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(f.type) or dataclasses.is_dataclass(value):
            if not dataclasses.is_dataclass(value):
                raise ValueError(f"config key {prefix}{f.name} must be a table, got {value!r}")
            check_types(value, f"{prefix}{f.name}.")
            continue
        kinds = [k.strip() for k in str(f.type).split("|")]
        if not any(_is(value, k) for k in kinds):
            raise ValueError(f"config key {prefix}{f.name} must be {' or '.join(kinds)}, got {value!r} "
                             f"({type(value).__name__})")
        if isinstance(value, float) and not math.isfinite(value):
            raise ValueError(f"config key {prefix}{f.name} must be finite, got {value!r}")


def set_key(data: dict[str, Any], dotted: str, value: Any) -> None:
    """Set ``a.b = value`` in a nested dict (used by sweeps and CLI overrides); a ValueError names the key
    when a part is empty or a parent holds a value, not a table (``human.epsilon.x``)."""
    parts = dotted.split(".")
    if not all(parts):
        raise ValueError(f"config key {dotted!r} has an empty part")
    *parents, leaf = parts
    for i, p in enumerate(parents):
        child = data.get(p)
        if child is None:
            child = data[p] = {}
        elif not isinstance(child, dict):
            raise ValueError(f"config key {dotted}: {'.'.join(parts[:i + 1])} is a value ({child!r}), not a table "
                             f"with keys")
        data = child
    if isinstance(data.get(leaf), dict) and data[leaf] and not isinstance(value, dict):
        raise ValueError(f"config key {dotted} is a table ({', '.join(f'{dotted}.{k}' for k in data[leaf])}), "
                         f"not a value; got {value!r}")
    data[leaf] = value

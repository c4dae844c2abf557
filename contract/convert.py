"""Turn a TOML table into a frozen dataclass, checking names, types and ranges.

The dataclass is the schema: its field names are the allowed keys (an unknown key is an error),
its annotations the types, its defaults the defaults and its field metadata the range checks:
``range``, the key's physical ``contract.ranges.Range`` (each element of a list is checked; a
fixed-length list may give one per element), and ``ordered`` (a pair [lo, hi] with lo < hi).
Errors are ``ScenarioError`` naming the key path, e.g. ``[planner] dt``.

An integer too long for Python to read (a JSON file's 5000 digits) arrives as a ``LongInteger``
(``json_int``, the JSON reader's hook) and is refused here, naming its key.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from dataclasses import dataclass
from typing import Any, Literal, Union, get_args, get_origin

from .errors import ScenarioError
from .ranges import Range, value_text

# digits: a JSON integer longer than this is read as a LongInteger (every range's bounds are
# far shorter, and Python refuses to read one of more than 4300 digits)
LONG_DIGITS = 30


@dataclass(frozen=True)
class LongInteger:
    """An integer of the file too long to be read as a number: refused by every key."""

    digits: int

    def __repr__(self) -> str:
        return f"an integer of {self.digits} digits"


def json_int(text: str) -> int | LongInteger:
    """``json.loads``' ``parse_int``: the integer, or a LongInteger when it is too long."""
    digits = len(text.lstrip("-"))
    return LongInteger(digits) if digits > LONG_DIGITS else int(text)


def _fmt(value: Any) -> str:
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**18:
        return value_text(value)  # never str() an integer that may be too long to print
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _type_name(tp: Any) -> str:
    origin = get_origin(tp)
    if tp is float:
        return "a number"
    if tp is int:
        return "an integer"
    if tp is str:
        return "a string"
    if tp is bool:
        return "true or false"
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in get_args(tp))
    if origin is tuple:
        args = get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return "a list"
        return f"a list of {len(args)} numbers"
    if dataclasses.is_dataclass(tp):
        return "a table"
    return str(tp)


def _check_range(value: Any, meta: typing.Mapping[str, Any], key: str) -> None:
    """The value within its key's physical range (a LongInteger never is)."""
    bounds = meta.get("range")
    if isinstance(bounds, Range) and (isinstance(value, LongInteger) or not bounds.holds(value)):
        raise ScenarioError(bounds.refusal(value, key.rpartition(" ")[2]), key=key)


def convert(tp: Any, value: Any, key: str, meta: typing.Mapping[str, Any] | None = None) -> Any:
    """Convert a TOML value ``value`` to the type ``tp``; ``key`` names it in errors."""
    meta = meta or {}
    origin = get_origin(tp)
    if origin in (Union, types.UnionType):
        args = [a for a in get_args(tp) if a is not type(None)]
        if value is None:
            return None
        if len(args) != 1:  # pragma: no cover - schema error, not user error
            raise TypeError(f"unsupported union {tp}")
        return convert(args[0], value, key, meta)
    if tp in (float, int) and isinstance(value, LongInteger):
        _check_range(value, meta, key)
        raise ScenarioError(f"{value!r} is too long to be read as a number", key=key)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ScenarioError(f"must be a number (got {_fmt(value)})", key=key)
        if isinstance(value, float) and not math.isfinite(value):
            raise ScenarioError(f"must be finite (got {value})", key=key)
        _check_range(value, meta, key)  # before float(): an integer may be beyond any float
        if isinstance(value, int) and abs(value) > 10**308:
            raise ScenarioError(f"{_fmt(value)} is beyond any number (1e308)", key=key)
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(f"must be an integer (got {_fmt(value)})", key=key)
        _check_range(value, meta, key)
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"must be true or false (got {_fmt(value)})", key=key)
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ScenarioError(f"must be a string (got {_fmt(value)})", key=key)
        if not value.strip():
            raise ScenarioError("must not be empty", key=key)
        return value
    if origin is Literal:
        if value not in get_args(tp):
            raise ScenarioError(f"must be {_type_name(tp)} (got {_fmt(value)})", key=key)
        return value
    if origin is tuple:
        return _tuple(tp, value, key, meta)
    if dataclasses.is_dataclass(tp):
        return from_table(tp, value, key)
    raise TypeError(f"unsupported type {tp} for {key}")  # pragma: no cover - schema error


def _tuple(tp: Any, value: Any, key: str, meta: typing.Mapping[str, Any]) -> tuple:
    """A TOML list as the tuple type ``tp`` (fixed length, or ``tuple[X, ...]``)."""
    args = get_args(tp)
    if not isinstance(value, list | tuple):
        raise ScenarioError(f"must be {_type_name(tp)} (got {_fmt(value)})", key=key)
    if len(args) == 2 and args[1] is Ellipsis:
        out = tuple(convert(args[0], v, f"{key}[{i}]", meta) for i, v in enumerate(value))
    else:
        if len(value) != len(args):
            raise ScenarioError(f"must be a list of {len(args)} values (got {len(value)})", key=key)
        out = tuple(
            convert(a, v, f"{key}[{i}]", _element(meta, i))
            for i, (a, v) in enumerate(zip(args, value, strict=False))
        )
    if meta.get("ordered") and len(out) == 2 and not out[0] < out[1]:
        raise ScenarioError(
            f"must be ordered [low, high] with low < high (got {list(out)})", key=key
        )
    return out


def _element(meta: typing.Mapping[str, Any], i: int) -> typing.Mapping[str, Any]:
    """The metadata of element ``i`` of a fixed-length list: its own Range where one per element
    is given."""
    bounds = meta.get("range")
    return {**meta, "range": bounds[i]} if isinstance(bounds, tuple) else meta


def from_table(cls: type, table: Any, key: str) -> Any:
    """Build dataclass ``cls`` from the TOML table ``table`` named ``key`` (e.g. ``[planner]``)."""
    if not isinstance(table, dict):
        raise ScenarioError(f"must be a table (got {_fmt(table)})", key=key)
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(table) - set(fields))
    if unknown:
        allowed = ", ".join(fields)
        raise ScenarioError(f"unknown key (allowed: {allowed})", key=f"{key} {unknown[0]}")
    kwargs = {}
    for name, f in fields.items():
        sub = f"{key} {name}"
        if name in table:
            kwargs[name] = convert(hints[name], table[name], sub, f.metadata)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ScenarioError("missing required key", key=sub)
    return cls(**kwargs)


def to_plain(obj: Any) -> Any:
    """A dataclass tree as plain JSON-able dicts, lists and numbers."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, list | tuple):
        return [to_plain(v) for v in obj]
    return obj

"""Every numeric key of the scenario schema, found from its dataclasses (never listed by hand).

``leaves()`` walks ``contract.scenario.Scenario`` down every table, nested table and array of
tables, and returns each numeric key (an int, a float, a list of them) with its ``Range`` per
element, its place in a scenario dict shaped like the TOML file and the name the loader gives it
in a refusal (``[[zones]] #1 z[0]``). ``BASE`` is a valid scenario that holds every table and
array, so that each key has a place to be written. ``numeric_fields()`` is every numeric field
of every dataclass of the schema, for the test that each has a range.
"""

from __future__ import annotations

import dataclasses
import tomllib
import types
import typing
from dataclasses import dataclass
from typing import Any, Union, get_args, get_origin

from contract.ranges import Range
from contract.scenario import Scenario

BASE = tomllib.loads(
    """
name = "ranges"
seed = 3
[world]
x = [0.0, 2000.0]
y = [0.0, 2000.0]
z = [0.0, 800.0]
origin = { lat = 32.9, lon = -97.9 }
[terrain]
kind = "peaks"
peaks = [{ x = 1000.0, y = 300.0, height = 100.0, sigma = 200.0 }]
[[zones]]
kind = "weather"
center = [1000.0, 1000.0]
radius = 200.0
z = [0.0, 600.0]
[formation]
shape = "custom"
slots = [[-60.0, 60.0, 0.0]]
[[uav]]
name = "lead"
start = [200.0, 200.0, 400.0]
[[uav]]
name = "w1"
start = [250.0, 150.0, 400.0]
[target]
position = [1700.0, 1700.0, 450.0]
[planner]
dt = 0.2
t_max = 1500.0
"""
)


@dataclass(frozen=True)
class Leaf:
    """One numeric key: where it is written, how refusals name it, its range per element."""

    path: tuple[str | int, ...]  # into a scenario dict, e.g. ("zones", 0, "z")
    key: str  # the loader's name of it, e.g. "[[zones]] #1 z"
    ranges: tuple[Range, ...]  # one per element (one for a number or a list of any length)
    shape: str  # "number", "fixed" (a list of len(ranges)), "list", "list of lists"
    integer: bool
    pair: bool  # a [low, high] pair: ordered, or low <= high

    def element_key(self, i: int) -> str:
        """The name of element ``i`` in a refusal."""
        return {
            "number": self.key,
            "fixed": f"{self.key}[{i}]",
            "list": f"{self.key}[0]",
            "list of lists": f"{self.key}[0][{i}]",
        }[self.shape]

    def value(self, elements: list) -> Any:
        """The key's value with these elements (one per range, or per inner element)."""
        if self.shape == "number":
            return elements[0]
        return {"fixed": elements, "list": elements[:1]}.get(self.shape, [elements])

    @property
    def size(self) -> int:
        return len(self.ranges) if self.shape in ("fixed", "list of lists") else 1


def _strip_none(tp: Any) -> Any:
    if get_origin(tp) in (Union, types.UnionType):
        args = [a for a in get_args(tp) if a is not type(None)]
        return args[0] if len(args) == 1 else tp
    return tp


def shape_of(tp: Any) -> tuple[str, int, bool] | None:
    """(shape, elements, integer) of a numeric type; None for any other."""
    tp = _strip_none(tp)
    if tp in (int, float):
        return "number", 1, tp is int
    args = get_args(tp)
    if get_origin(tp) is not tuple or not args:
        return None
    if len(args) == 2 and args[1] is Ellipsis:
        inner = shape_of(args[0])
        if inner is None:
            return None
        return ("list", 1, inner[2]) if inner[0] == "number" else ("list of lists", *inner[1:])
    if all(a in (int, float) for a in args):
        return "fixed", len(args), args[0] is int
    return None


def _tables(cls: type) -> list[tuple[str, type, bool]]:
    """The fields of ``cls`` that are tables: (name, dataclass, an array of them)."""
    out = []
    for f in dataclasses.fields(cls):
        tp = _strip_none(typing.get_type_hints(cls)[f.name])
        args = get_args(tp)
        if dataclasses.is_dataclass(tp):
            out.append((f.name, tp, False))
        elif get_origin(tp) is tuple and args and dataclasses.is_dataclass(args[0]):
            out.append((f.name, args[0], True))
    return out


def _walk(cls: type, path: tuple, key: str, out: list[Leaf]) -> None:
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if f.metadata.get("internal"):
            continue
        shape = shape_of(hints[f.name])
        if shape is not None:
            bounds = f.metadata.get("range")
            ranges = bounds if isinstance(bounds, tuple) else (bounds,) * shape[1]
            pair = bool(f.metadata.get("ordered") or f.metadata.get("low_high"))
            name = f.name if not key else f"{key} {f.name}"
            out.append(Leaf((*path, f.name), name, ranges, shape[0], shape[2], pair))
    for name, sub, array in _tables(cls):
        if not key:  # a table of the scenario: [name], [[name]] #1
            sub_key = f"[[{name}]] #1" if array else f"[{name}]"
        else:
            sub_key = f"{key} {name}[0]" if array else f"{key} {name}"
        _walk(sub, (*path, name, 0) if array else (*path, name), sub_key, out)


def leaves() -> list[Leaf]:
    """Every numeric key of the schema, top-level ``seed`` first."""
    out: list[Leaf] = []
    _walk(Scenario, (), "", out)
    return out


def numeric_fields() -> list[tuple[str, dataclasses.Field]]:
    """(``Class.field``, field) for every numeric field of every dataclass of the schema."""
    seen, out, todo = set(), [], [Scenario]
    while todo:
        cls = todo.pop()
        if cls in seen:
            continue
        seen.add(cls)
        hints = typing.get_type_hints(cls)
        out += [(f"{cls.__name__}.{f.name}", f) for f in dataclasses.fields(cls)
                if shape_of(hints[f.name]) is not None and not f.metadata.get("internal")]  # fmt: skip
        todo += [sub for _, sub, _ in _tables(cls)]
    return out


def put(data: dict, path: tuple, value: Any) -> None:
    """Write ``value`` at ``path`` into ``data`` (tables made where missing)."""
    node = data
    for part in path[:-1]:
        node = node[part] if isinstance(part, int) else node.setdefault(part, {})
    node[path[-1]] = value

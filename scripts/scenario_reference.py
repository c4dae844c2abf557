"""docs/scenario.md, the reference of every key a scenario file accepts, generated from contract/.

    python scripts/scenario_reference.py          # rewrite docs/scenario.md
    python scripts/scenario_reference.py --check  # exit 1 if docs/scenario.md is stale

Nothing here is a list of keys kept by hand; each part of the reference comes from the code:

- the tables: the fields of ``contract.scenario.Scenario`` that the parser accepts (its
  ``_TABLES``: a field marked ``metadata={"internal": True}`` is not a key), then the fields of
  each table's dataclass (``contract.convert.from_table`` accepts every one). A field whose type
  is a dataclass is a nested table ``[a.b]``, a tuple of dataclasses an array ``[[a.b]]``;
- type and default: the annotations and the defaults (None: the key is absent unless given;
  ``metadata={"doc_default": ...}`` words a default the parser fills in by hand);
- range: the metadata the parser checks: ``range``, the key's ``contract.ranges.Range`` (one
  per element of a list where the elements differ), ``ordered`` and ``low_high``; the choices
  of a ``Literal`` are its type. The reasons of the ranges make the last section;
- unit: a numeric key's ``Range``; any other key's comment starts ``UNIT, `` (``-``: no unit;
  a bool, a string, a choice and a table have none);
- meaning: the field's comment in contract/*.py: its trailing comment, else the comment lines
  right above it, else its class docstring's bullet ``- ``key``: ...``;
- each section's text: the class docstring (less the bullets used as meanings).
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import functools
import inspect
import io
import itertools
import json
import re
import sys
import tokenize
import types
import typing
from pathlib import Path
from typing import Any, Literal, Union, get_args, get_origin

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from contract.ranges import Range  # noqa: E402
from contract.scenario import _TABLES, Scenario  # noqa: E402  (the keys the parser accepts)

DOC = ROOT / "docs" / "scenario.md"
COMMAND = "python scripts/scenario_reference.py"
_ATOM = r"(?:m|s|deg|rad|px|GiB|N|kg|Hz)(?:\^-?\d+)?"
# a comment's unit: "-" (none), a word for a pure number, or SI-style: m/s^2, 1/m^2, s^4/m^2
UNIT = re.compile(rf"-|fraction|count|factor|ratio|(?:1|{_ATOM})(?:/{_ATOM})*")


@dataclasses.dataclass(frozen=True)
class Key:
    """One key of a table, every cell as the reference shows it."""

    name: str
    type: str
    unit: str
    default: str | None  # the default as a TOML value; None: required or absent (``note``)
    note: str  # "required", "absent" or words, where ``default`` is None
    range: str
    meaning: str
    table: str | None = None  # the section of a nested table's key, e.g. "[world.origin]"
    reasons: tuple[str, ...] = ()  # the reasons of its Range(s)


@dataclasses.dataclass(frozen=True)
class Section:
    """One table: ``path`` its place in the file (() for the top level), ``array`` for [[...]]."""

    title: str
    path: tuple[str, ...]
    array: bool
    required: bool
    text: str
    keys: tuple[Key, ...]


def _strip_none(tp: Any) -> Any:
    if get_origin(tp) in (Union, types.UnionType):
        args = [a for a in get_args(tp) if a is not type(None)]
        return args[0] if len(args) == 1 else tp
    return tp


def _table_of(tp: Any) -> tuple[type | None, bool]:
    """(dataclass, is an array) for a table-typed field, (None, False) for a plain key."""
    tp = _strip_none(tp)
    if dataclasses.is_dataclass(tp):
        return tp, False
    args = get_args(tp)
    if get_origin(tp) is tuple and len(args) == 2 and args[1] is Ellipsis:
        if dataclasses.is_dataclass(args[0]):
            return args[0], True
    return None, False


def type_name(tp: Any) -> str:
    """The type as a TOML user writes it."""
    tp = _strip_none(tp)
    names = {float: "float", int: "int", bool: "bool", str: "string"}
    if tp in names:
        return names[tp]
    if get_origin(tp) is Literal:
        return " | ".join(json.dumps(a) for a in get_args(tp))
    if get_origin(tp) is tuple:
        args = get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"[{type_name(args[0])}, ...]"
        return "[" + ", ".join(type_name(a) for a in args) + "]"
    raise TypeError(f"no TOML name for {tp}")  # a new kind of annotation: teach it here


def _number(v: float) -> str:
    if isinstance(v, int) and not isinstance(v, bool):
        return f"{v:_}" if abs(v) >= 10_000 else str(v)
    if v.is_integer() and abs(v) >= 1e6:
        mantissa, exp = f"{v:.15e}".split("e")
        text = f"{mantissa.rstrip('0').rstrip('.')}e{int(exp)}"
        return text if float(text) == v else repr(v)
    text = repr(v)
    if "e" in text:
        mantissa, exp = text.split("e")
        text = f"{mantissa}e{int(exp)}"
    return text


def toml_value(v: Any) -> str:
    """A default as a TOML value."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return _number(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, tuple | list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(f"no TOML value for {v!r}")


def range_text(meta: typing.Mapping[str, Any], tp: Any, name: str) -> str:
    """``0 < dt ≤ 10``, ``-120 ≤ wind[i] ≤ 120``, ``-1e7 ≤ start[0], start[1] ≤ 1e7 and ...``,
    then the rules of a pair."""
    bounds, parts = meta.get("range"), []
    if isinstance(bounds, tuple):  # one Range per element: equal neighbours share a text
        groups = itertools.groupby(enumerate(bounds), key=lambda item: item[1])
        texts = (r.text(", ".join(f"{name}[{i}]" for i, _ in g)) for r, g in groups)
        parts.append(" and ".join(texts))
    elif bounds is not None:
        parts.append(bounds.text(f"{name}[i]" if get_origin(_strip_none(tp)) is tuple else name))
    parts += ["low < high"] * bool(meta.get("ordered")) + ["low ≤ high"] * bool(
        meta.get("low_high")
    )
    return "; ".join(parts).replace("<=", "≤") or "-"


@functools.cache
def _module_comments(path: str) -> tuple[ast.Module, dict[int, str], frozenset[int]]:
    """The module's tree, its comments by line, and the lines that hold only a comment."""
    text = Path(path).read_text()
    comments = {
        tok.start[0]: tok.string.lstrip("#").strip()
        for tok in tokenize.generate_tokens(io.StringIO(text).readline)
        if tok.type == tokenize.COMMENT
    }
    lines = text.splitlines()
    alone = frozenset(n for n in comments if lines[n - 1].lstrip().startswith("#"))
    return ast.parse(text), comments, alone


def _bullets(doc: str) -> dict[str, str]:
    """A docstring's ``- ``key``: text`` bullets, by key."""
    found: dict[str, str] = {}
    current: str | None = None
    for line in doc.splitlines():
        m = re.match(r"- ``(\w+)``: (.*)", line)
        if m:
            current = m.group(1)
            found[current] = m.group(2)
        elif current and line.startswith("  "):
            found[current] += " " + line.strip()
        else:
            current = None
    return found


def _without(doc: str, used: set[str]) -> str:
    """The docstring less the bullets of ``used``."""
    lines, skip = [], False
    for line in doc.splitlines():
        m = re.match(r"- ``(\w+)``: ", line)
        skip = bool(m and m.group(1) in used) or (skip and not m and line.startswith("  "))
        if not skip:
            lines.append(line)
    return re.sub(r"\n{3,}", "\n\n", "\n".join(lines)).strip()


def field_docs(cls: type) -> tuple[dict[str, str], str]:
    """Each field's comment (see the module's text), and the class text for its section."""
    tree, comments, alone = _module_comments(inspect.getsourcefile(cls))
    node = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == cls.__name__)
    doc = inspect.cleandoc(cls.__doc__ or "")
    bullets = _bullets(doc)
    out: dict[str, str] = {}
    used: set[str] = set()
    for stmt in node.body:
        if not (isinstance(stmt, ast.AnnAssign) and isinstance(stmt.target, ast.Name)):
            continue
        name = stmt.target.id
        lines = [comments[n] for n in range(stmt.lineno, stmt.end_lineno + 1) if n in comments]
        if not lines:
            n = stmt.lineno - 1
            while n in alone:
                lines.insert(0, comments[n])
                n -= 1
        if not lines and name in bullets:
            lines = [bullets[name]]
            used.add(name)
        out[name] = " ".join(lines)
    return out, _without(doc, used)


def unit_and_meaning(doc: str, tp: Any) -> tuple[str, str]:
    """``UNIT, meaning`` split; a bool, string, choice or table has no unit ("-")."""
    unitless = _strip_none(tp) in (bool, str) or get_origin(_strip_none(tp)) is Literal
    head, sep, rest = doc.partition(", ")
    if UNIT.fullmatch(head.strip()):
        return head.strip(), rest.strip() if sep else ""
    return ("-" if unitless or _table_of(tp)[0] else ""), doc.strip()


def _title(path: tuple[str, ...], array: bool) -> str:
    name = ".".join(path)
    return f"[[{name}]]" if array else f"[{name}]"


def _key(f: dataclasses.Field, tp: Any, doc: str, sub: str | None) -> Key:
    unit, meaning = unit_and_meaning(doc, tp)
    bounds = f.metadata.get("range")
    ranges: tuple[Range, ...] = bounds if isinstance(bounds, tuple) else (bounds,) * bool(bounds)
    if ranges:
        if unit:  # the Range holds the unit: a second one in the comment could disagree
            raise ValueError(f"{f.name}: its unit is its Range's; write its comment as a meaning")
        units = {r.unit for r in ranges}
        if len(units) != 1:
            raise ValueError(f"{f.name}: its elements' Ranges disagree on the unit: {units}")
        unit = units.pop()
    default: str | None = None
    note = "required"
    if f.default is not dataclasses.MISSING:
        if f.default is None:
            note = "absent"
        else:
            value = float(f.default) if _strip_none(tp) is float else f.default
            default = toml_value(value)
    elif f.default_factory is not dataclasses.MISSING:
        note = "its keys' defaults"
    note = f.metadata.get("doc_default", note)
    kind = f"table, see `{sub}`" if sub else type_name(tp)
    meta_range = range_text(f.metadata, tp, f.name)
    reasons = tuple(dict.fromkeys(r.why for r in ranges))
    return Key(f.name, kind, unit, default, note, meta_range, meaning, sub, reasons)


def _sections(
    cls: type, path: tuple[str, ...], array: bool, required: bool, out: list[Section]
) -> None:
    docs, text = field_docs(cls)
    hints = typing.get_type_hints(cls)
    keys, nested = [], []
    for f in dataclasses.fields(cls):  # from_table accepts every field of a table
        sub_cls, sub_array = _table_of(hints[f.name])
        sub = _title((*path, f.name), sub_array) if sub_cls else None
        keys.append(_key(f, hints[f.name], docs.get(f.name, ""), sub))
        if sub_cls:
            nested.append((sub_cls, (*path, f.name), sub_array))
    out.append(Section(_title(path, array), path, array, required, text, tuple(keys)))
    for sub_cls, sub_path, sub_array in nested:
        _sections(sub_cls, sub_path, sub_array, False, out)


def reference() -> list[Section]:
    """Every section of the reference, in the order of the file: top-level keys, then tables."""
    docs, text = field_docs(Scenario)
    hints = typing.get_type_hints(Scenario)
    top, tables = [], []
    for name, f in _TABLES.items():
        cls, array = _table_of(hints[name])
        if cls is None:
            top.append(_key(f, hints[name], docs.get(name, ""), None))
        else:
            required = f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
            _sections(cls, (name,), array, required, tables)
    return [Section("top level", (), False, True, text, tuple(top)), *tables]


INTRO = f"""\
# Scenario file reference

<!-- Generated by scripts/scenario_reference.py from contract/*.py: do not edit by hand. -->

Every key a scenario file (TOML) accepts, table by table, generated from the schema's
dataclasses in `contract/` (their types, defaults, range checks and the comment beside each
field). After changing one, run `{COMMAND}`; with `--check` it exits 1
while this file is stale (`tests/test_scenario_reference.py` checks it too). `scenarios/*.toml`
are worked examples; a run's `scenario.json` holds the same keys with every default filled in.

How to read the tables:

- **type**: `float` is any finite number (`1` and `1.0` alike), `int` a whole number, `bool`
  `true` or `false`, `string` a non-empty string, `"a" | "b"` one of these strings, `[float,
  float]` a list of exactly that many values, `[float, ...]` a list of any length. A nested
  table may be written as its own section (`[world.origin]`) or inline (`origin = {{lat = 32.9,
  lon = -97.9}}`); an array of tables (`[[zones]]`) is one section per item.
- **unit**: SI (`m`, `s`, `m/s^2`, `rad`, `deg` ...), `px` pixels; a pure number: `fraction` (a
  share of 1), `count`, `factor` or `ratio`; `-` none (a switch, a name, a choice, a table).
- **default**: the value when the key is left out. *required*: it must be given. *absent*: the
  key has no value unless given (the code's `None`; the meaning says what its absence means).
- **range**: the key's physical range, checked when the file is loaded, with the cross-key
  rules the meanings state; `x[i]` stands for every element of a list, `low < high` is the
  order of a pair. The reason of each range is in the last section. An unknown key, a wrong
  type or a value out of range refuses the file with one line naming the key, for example
  `[flight] control_dt: 100 s is outside the physical range 0 < control_dt <= 0.1 s (no
  quadrotor's attitude loop holds at under 10 Hz)`.
"""


def _cell(text: str) -> str:
    return text.replace("``", "`").replace("|", "\\|")


def render(sections: list[Section] | None = None) -> str:
    """The whole of docs/scenario.md."""
    parts = [INTRO]
    for s in sections or reference():
        heading = "Top-level keys" if not s.path else f"`{s.title}`"
        parts.append(f"## {heading}\n")
        if s.text:
            parts.append(s.text.replace("``", "`") + "\n")
        if s.path and s.required:
            parts.append("Required." + (" Repeat the table once per item." if s.array else ""))
            parts[-1] += "\n"
        elif s.array:
            parts.append("Optional (none by default); repeat the table once per item.\n")
        rows = ["| key | type | unit | default | range | meaning |", "| --- " * 6 + "|"]
        for k in s.keys:
            default = f"`{k.default}`" if k.default is not None else f"*{k.note}*"
            cells = [f"`{k.name}`", f"`{k.type}`" if not k.table else k.type, k.unit, default]
            cells += [k.range, k.meaning]
            rows.append("| " + " | ".join(_cell(c) for c in cells) + " |")
        parts.append("\n".join(rows) + "\n")
    parts.append(_reasons(sections or reference()))
    return "\n".join(parts)


def _reasons(sections: list[Section]) -> str:
    """The last section: each reason of a range once, with the keys it bounds."""
    keys: dict[str, list[str]] = {}
    for s in sections:
        for k in s.keys:
            for why in k.reasons:
                keys.setdefault(why, []).append(f"{s.title} {k.name}" if s.path else k.name)
    rows = ["| why | keys |", "| --- | --- |"]
    rows += [
        f"| {_cell(why)} | {', '.join(f'`{n}`' for n in names)} |" for why, names in keys.items()
    ]
    return (
        "## Why these ranges\n\n"
        "Each range is an absolute bound: a value no atmosphere, airframe or Earth-bound frame "
        "has, never what one airframe can fly (that is the quadrotor's own check, "
        "[flight.md](flight.md)). A refusal gives the reason.\n\n" + "\n".join(rows) + "\n"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if the file is stale")
    args = parser.parse_args(argv)
    text = render()
    if args.check:
        if not DOC.is_file() or DOC.read_text() != text:
            print(f"{DOC.relative_to(ROOT)} is stale: run {COMMAND}", file=sys.stderr)
            return 1
        return 0
    from contract.atomic import save_text

    save_text(DOC, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())

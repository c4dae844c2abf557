"""The physical range of every numeric scenario key (``contract.ranges``), held to the loader.

(a) every numeric field of the schema declares a ``Range``, found by walking the dataclasses
(``tests/schema_leaves.py``), so a new key cannot skip it; (b) ``Range`` against its own
definition written out again (interval membership, its text, its refusal); (c) for EVERY
numeric key, its closed edges and a value just inside its open ones are never refused for their
range, the nearest floats (integers) beyond are, naming the key, the value, the range and the
reason, and NaN and infinities are refused; (d) Hypothesis draws values across and outside
each key's range and runs ``uavform plan`` in-process on them (the planner replaced by a
sentinel, as in ``tests/test_fuzz.py``): outside is refused in one line naming the key, exit 2,
nothing written; inside is accepted, or refused by a rule between keys, never by its range;
(e) the measured crashes: a wind or gust of 1e300 m/s (MuJoCo's SIGSEGV), a control period of
100 s, an integer of 5000 digits in a JSON or TOML file, each refused in one line.
"""

from __future__ import annotations

import copy
import json
import math
import os
import shutil
from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from schema_leaves import BASE, Leaf, leaves, numeric_fields, put
from test_fuzz import PlannerReached, plan_in_process

import planner.api
from contract.errors import ScenarioError
from contract.ranges import Range, number_text
from harness.setup import scenario_from_dict

LEAVES = leaves()
RANGE_WORDS = "is outside the physical range"


def test_every_numeric_field_declares_its_range():
    fields = numeric_fields()
    assert len(fields) > 130  # the walk reaches every table (the test cannot pass on none)
    missing = []
    for name, f in fields:
        bounds = f.metadata.get("range")
        each = bounds if isinstance(bounds, tuple) else (bounds,)
        if not each or not all(isinstance(r, Range) for r in each):
            missing.append(name)
    assert not missing, f"numeric keys without a contract.ranges.Range: {missing}"
    assert len(LEAVES) == len(fields)  # and each of them has its place in a scenario file


def test_a_range_is_its_interval():
    closed = Range("m", "why", ge=-1.0, le=2.0)
    half_open = Range("s", "why", gt=0.0, le=0.1)
    # membership of [a, b] and (a, b], written out: a <= v <= b, a < v <= b
    for v in (-1.0001, -1.0, 0.0, 2.0, 2.0001, math.nan, math.inf):
        assert closed.holds(v) == (-1.0 <= v <= 2.0)
        assert half_open.holds(v) == (0.0 < v <= 0.1)
    assert not half_open.holds(0.0) and half_open.holds(math.nextafter(0.0, 1.0))
    assert half_open.text("control_dt") == "0 < control_dt <= 0.1"
    assert half_open.refusal(100.0, "control_dt") == (
        "100 s is outside the physical range 0 < control_dt <= 0.1 s (why)"
    )
    assert half_open.refusal(math.nextafter(0.1, 1.0), "dt").startswith(
        "0.10000000000000002 s is outside"  # never rounded into the range it is outside of
    )
    assert Range("count", "why", ge=1, le=10**6).refusal(0, "n") == (
        "0 is outside the physical range 1 <= n <= 1e6 (why)"  # a pure number has no unit
    )
    assert (
        Range("-", "w", ge=0, le=2**53)
        .refusal(10**5000, "seed")
        .startswith("an integer of about 5001 digits is outside")
    )
    for bad in (
        {"ge": 0.0},
        {"le": 1.0},
        {"ge": 0.0, "gt": 0.0, "le": 1.0},
        {"ge": 1.0, "le": 0.0},
    ):
        with pytest.raises(TypeError):
            Range("m", "why", **bad)
    assert [number_text(v) for v in (1e7, -120.0, 0.01, 2**31 - 1, 10**6, 5e5, 1e-12)] == [
        "1e7", "-120", "0.01", "2147483647", "1e6", "5e5", "1e-12"
    ]  # fmt: skip


def _load(leaf: Leaf, elements: list) -> ScenarioError | None:
    """The scenario loaded (every check but the quadrotor model's) with ``leaf`` set: refused
    in one ScenarioError or accepted, never another exception."""
    data = copy.deepcopy(BASE)
    put(data, leaf.path, leaf.value(elements))
    try:
        scenario_from_dict(data, base_dir=".", source="<test>")
    except ScenarioError as err:
        return err
    return None


def _edges(r: Range, integer: bool) -> tuple[list[float], list[float]]:
    """(inside: the closed edges, the nearest values inside the open ones; outside: the nearest
    values beyond the closed edges, the open edges themselves)."""
    if integer:
        lo, hi = int(r.low), int(r.high)
        inside = [lo if r.ge is not None else lo + 1, hi if r.le is not None else hi - 1]
        return inside, [inside[0] - 1, inside[1] + 1]
    inside = [r.low if r.ge is not None else math.nextafter(r.low, math.inf)]
    inside.append(r.high if r.le is not None else math.nextafter(r.high, -math.inf))
    return inside, [math.nextafter(inside[0], -math.inf), math.nextafter(inside[1], math.inf)]


def _middle(leaf: Leaf) -> list:
    """A value of every element inside its range, increasing (so a pair is ordered)."""
    out = []
    for i in range(leaf.size):
        r = leaf.ranges[min(i, len(leaf.ranges) - 1)]
        v = r.low + (r.high - r.low) * (i + 1) / (leaf.size + 1)
        out.append(round(v) if leaf.integer else v)
    return out


@pytest.mark.parametrize("leaf", LEAVES, ids=lambda leaf: leaf.key)
def test_every_key_refuses_beyond_its_range_and_never_at_its_edges(leaf):
    for i in range(leaf.size):
        r = leaf.ranges[min(i, len(leaf.ranges) - 1)]
        key, name = leaf.element_key(i), leaf.element_key(i).rpartition(" ")[2]
        inside, outside = _edges(r, leaf.integer)
        nonfinite = [] if leaf.integer else [math.nan, math.inf, -math.inf]
        for v in inside:
            err = _load(leaf, [*_middle(leaf)[:i], v, *_middle(leaf)[i + 1 :]])
            assert err is None or RANGE_WORDS not in err.problem, f"{key} = {v!r}: {err}"
        for v in [*outside, *nonfinite]:
            err = _load(leaf, [*_middle(leaf)[:i], v, *_middle(leaf)[i + 1 :]])
            assert err is not None and err.key == key, f"{key} = {v!r}: {err}"
            if not math.isfinite(v):
                assert err.problem == f"must be finite (got {v})"
            else:
                assert err.problem == r.refusal(v, name)
                assert RANGE_WORDS in err.problem and r.why in err.problem


def _inside(r: Range, integer: bool) -> st.SearchStrategy:
    if integer:
        lo = int(r.low) + (r.gt is not None)
        hi = int(r.high) - (r.lt is not None)
        return st.one_of(st.sampled_from([lo, hi]), st.integers(lo, hi))
    edges = [v for v in (r.ge, r.le) if v is not None]
    inner = st.floats(r.low, r.high, exclude_min=r.gt is not None, exclude_max=r.lt is not None)
    return st.one_of(st.sampled_from(edges), inner) if edges else inner


def _outside(r: Range, integer: bool) -> st.SearchStrategy:
    if integer:
        lo = int(r.low) - (r.ge is not None)
        hi = int(r.high) + (r.le is not None)
        return st.one_of(st.integers(max_value=lo), st.integers(min_value=hi))
    below = st.floats(max_value=r.low, exclude_max=r.ge is not None, allow_infinity=False)
    above = st.floats(min_value=r.high, exclude_min=r.le is not None, allow_infinity=False)
    return st.one_of(below, above)


@st.composite
def drawn(draw):
    """(leaf, which element is drawn outside or non-finite, how, the key's value)."""
    leaf = draw(st.sampled_from(LEAVES))
    how = draw(
        st.sampled_from(["inside", "inside", "outside"] + ["nonfinite"] * (not leaf.integer))
    )
    broken = draw(st.integers(0, leaf.size - 1))
    elements = []
    for i in range(leaf.size):
        r = leaf.ranges[min(i, len(leaf.ranges) - 1)]
        if i == broken and how == "outside":
            elements.append(draw(_outside(r, leaf.integer)))
        elif i == broken and how == "nonfinite":
            elements.append(draw(st.sampled_from([math.nan, math.inf, -math.inf])))
        else:
            elements.append(draw(_inside(r, leaf.integer)))
    if how == "inside" and leaf.pair:
        elements.sort()
    return leaf, broken, how, elements


@settings(
    max_examples=int(os.environ.get("UAVFORM_FUZZ_EXAMPLES", "150")),
    deadline=None,
    derandomize="UAVFORM_FUZZ_EXAMPLES" not in os.environ,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
    database=None,
)
@given(case=drawn())
def test_drawn_values_are_refused_by_their_range_or_not_at_all(case, tmp_path, capsys, monkeypatch):
    leaf, broken, how, elements = case
    monkeypatch.setattr(planner.api, "plan", _reached)
    for old in tmp_path.iterdir():  # hypothesis reuses the function's tmp_path
        shutil.rmtree(old) if old.is_dir() else old.unlink()
    data = copy.deepcopy(BASE)
    put(data, leaf.path, leaf.value(elements))
    path = tmp_path / "s.json"
    path.write_text(json.dumps(data))
    m = plan_in_process(path, tmp_path / "out", capsys)
    event(f"{how}: {'accepted' if m is None else 'refused'}")
    if how == "inside":
        assert m is None or RANGE_WORDS not in m["problem"], m[0]
    else:
        assert m is not None and m["key"] == leaf.element_key(broken), m and m[0]
        assert RANGE_WORDS in m["problem"] or m["problem"].startswith("must be finite"), m[0]


def _reached(*args, **kwargs):
    raise PlannerReached


SMALL = (Path(__file__).resolve().parents[1] / "scenarios" / "small.toml").read_text()
WIND = "the strongest surface gust measured is 113 m/s"
SEED = "0 <= seed <= 9007199254740992 (an integer every JSON reader holds exactly)"
# (id, file name, text, the refusal after "uavform: error: FILE: ")
CRASHES = [
    (
        "wind-1e300",
        "s.toml",
        SMALL + "\n[disturbances]\nwind = [1e300, 0.0, 0.0]\n",
        "[disturbances] wind[0]: 1e+300 m/s is outside the physical range -120 <= wind[0] <= "
        f"120 m/s ({WIND})",
    ),
    (
        "gust-1e300",
        "s.toml",
        SMALL + "\n[disturbances]\ngust_sigma = 1e300\n",
        "[disturbances] gust_sigma: 1e+300 m/s is outside the physical range 0 <= gust_sigma <= "
        "50 m/s (at 50 m/s rms a 2.3-sigma gust already passes the strongest measured, 113 m/s)",
    ),
    (
        "control-dt-100",
        "s.toml",
        SMALL + "\n[flight]\ncontrol_dt = 100.0\n",
        "[flight] control_dt: 100 s is outside the physical range 0 < control_dt <= 0.1 s (no "
        "quadrotor's attitude loop holds at under 10 Hz)",
    ),
    (
        "json-5000-digits-seed",
        "s.json",
        json.dumps({**BASE, "seed": 7}).replace('"seed": 7', '"seed": ' + "7" * 5000),
        f"seed: an integer of 5000 digits is outside the physical range {SEED}",
    ),
    (
        "json-5000-digits-wind",
        "s.json",
        json.dumps({**BASE, "disturbances": {"wind": [7, 0, 0]}}).replace(
            "[7,", "[-" + "7" * 5000 + ","
        ),
        "[disturbances] wind[0]: an integer of 5000 digits m/s is outside the physical range -120 "
        f"<= wind[0] <= 120 m/s ({WIND})",
    ),
    (
        "json-5000-digits-name",
        "s.json",
        json.dumps({**BASE, "name": 7}).replace('"name": 7', '"name": ' + "7" * 5000),
        "name: must be a string (got an integer of 5000 digits)",
    ),
    (
        "toml-5000-digits",
        "s.toml",
        SMALL + "\n[disturbances]\ngust_length = " + "1" * 5000 + "\n",
        f"line {SMALL.count(chr(10)) + 3}: an integer of 5000 digits is outside the physical "
        "range of every key",
    ),
    (  # a hexadecimal integer is read whatever its length (its base is a power of 2)
        "toml-hex-5000-digits",
        "s.toml",
        SMALL.replace("\nseed = ", "\nseed = 0x" + "f" * 5000 + "\n# ", 1),
        f"seed: an integer of about 6021 digits is outside the physical range {SEED}",
    ),
]


@pytest.mark.parametrize("out_exists", [False, True], ids=["no-out", "out-with-a-run"])
@pytest.mark.parametrize(
    "name, text, message", [c[1:] for c in CRASHES], ids=[c[0] for c in CRASHES]
)
def test_the_measured_crashes_are_refused_in_one_line(
    tmp_path, capsys, monkeypatch, name, text, message, out_exists
):
    monkeypatch.setattr(planner.api, "plan", _reached)
    path = tmp_path / name
    path.write_text(text)
    out = tmp_path / "out"
    if out_exists:  # a folder holding a finished run: left exactly as it was
        out.mkdir()
        (out / "plan.npz").write_bytes(b"an earlier run's plan")
    m = plan_in_process(path, out, capsys)  # exit 2, one line, --out unchanged
    assert m is not None and m[0] == f"uavform: error: {path}: {message}"

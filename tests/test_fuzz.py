"""Fuzzing the scenario schema: every scenario is refused up front in one line, or accepted.

Hypothesis changes a valid scenario (a key's value replaced by another type, scaled by 1e-9 ...
1e300, dropped, or an unknown key added) and runs ``uavform plan`` on it in-process. The
planner's entry point is replaced by a sentinel, so a refusal is proven to come before any
planning step (the sentinel was never reached) and to write nothing (the ``--out`` folder does
not exist); the message must be the one line ``uavform: error: FILE: KEY: problem``. A
scenario that is accepted reaches the sentinel; the slow variant plans those for real.
"""

from __future__ import annotations

import copy
import json
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

import planner.api
from contract.errors import ScenarioError
from harness.cli import main
from harness.setup import load_scenario

ROOT = Path(__file__).resolve().parents[1]

BASE = tomllib.loads(
    """
name = "fuzz"
seed = 3
[world]
x = [0.0, 2000.0]
y = [0.0, 2000.0]
z = [0.0, 800.0]
[terrain]
kind = "peaks"
count = 2
height = [50.0, 150.0]
sigma = [150.0, 300.0]
[[zones]]
kind = "radar"
center = [1000.0, 1000.0]
radius = 200.0
[formation]
spacing = 100.0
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
[flight]
physics_dt = 0.002
control_dt = 0.01
log_dt = 0.1
"""
)

# (path into the scenario dict, a valid value's kind): the leaves the fuzzer changes.
LEAVES = [
    ("name",),
    ("seed",),
    ("world", "x"),
    ("world", "y"),
    ("world", "z"),
    ("terrain", "kind"),
    ("terrain", "count"),
    ("terrain", "height"),
    ("terrain", "sigma"),
    ("terrain", "resolution"),
    ("terrain", "clearance"),
    ("zones", 0, "radius"),
    ("zones", 0, "center"),
    ("zones", 0, "kind"),
    ("formation", "spacing"),
    ("formation", "angle_deg"),
    ("formation", "shape"),
    ("uav", 0, "name"),
    ("uav", 1, "name"),
    ("uav", 0, "start"),
    ("uav", 1, "start"),
    ("target", "position"),
    ("limits", "separation"),
    ("limits", "v_horizontal"),
    ("planner", "dt"),
    ("planner", "t_max"),
    ("flight", "physics_dt"),
    ("flight", "control_dt"),
    ("flight", "log_dt"),
]
SCALES = [0.0, -1.0, 1e-9, 1e-3, 0.5, 0.99, 1.01, 2.0, 1e3, 1e9, 1e300]
OTHER = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**20), 10**20),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=6),
    st.lists(st.floats(-1e4, 1e4), max_size=4),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)
LINE = re.compile(r"uavform: error: (?P<file>[^:]+\.(json|toml)): (?P<key>[^:]+): (?P<problem>.+)")
KEY = re.compile(r"(name|seed|\[\[?[a-z_]+\]\]?( #\d+)?( [a-z_]+(\[\d\])?)?)")


def _get(data, path):
    """The container of the leaf at ``path`` and its key; (None, None) where an earlier change
    removed or replaced a container on the way."""
    for p in path[:-1]:
        if isinstance(data, dict) and isinstance(p, str):
            data = data.setdefault(p, {})
        elif isinstance(data, list) and isinstance(p, int) and p < len(data):
            data = data[p]
        else:
            return None, None
    return (data, path[-1]) if isinstance(data, dict) else (None, None)


def _scale(value, factor):
    if isinstance(value, bool) or value is None:
        return value
    if isinstance(value, int | float):
        return value * factor if isinstance(value, float) else int(value * factor)
    if isinstance(value, list):
        return [_scale(v, factor) for v in value]
    return value


@st.composite
def scenarios(draw):
    data = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(LEAVES))
        table, key = _get(data, path)
        if table is None:
            continue
        how = draw(st.sampled_from(["scale", "scale", "other", "drop", "unknown"]))
        if how == "scale":
            table[key] = _scale(table.get(key, 1.0), draw(st.sampled_from(SCALES)))
        elif how == "other":
            table[key] = draw(OTHER)
        elif how == "drop":
            table.pop(key, None)
        else:
            table[f"{key}_typo" if isinstance(key, str) else "typo"] = 1.0
    return data


class PlannerReached(BaseException):
    """Raised by the stand-in planner: the scenario was accepted (not an Exception, so the CLI
    does not turn it into a refusal)."""


def plan_in_process(path: Path, out: Path, capsys) -> re.Match | None:
    """``uavform plan PATH --out OUT`` in-process: None if accepted (the planner was reached),
    else the refusal's line (file, key, problem), asserted to be one line, exit 2, nothing
    written to ``out``."""
    before = _state(out)
    try:
        code = main(["-q", "plan", str(path), "--out", str(out)])
    except PlannerReached:
        capsys.readouterr()
        return None
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    m = LINE.fullmatch(lines[0])
    assert m, lines[0]
    assert "internal error" not in lines[0] and "Traceback" not in err
    assert _state(out) == before  # nothing written: not created, or its files unchanged
    return m


def _state(out: Path) -> dict | bool:
    """What ``out`` holds: its files' bytes by name, or whether it exists at all."""
    if not out.is_dir():
        return out.exists()
    return {
        str(p.relative_to(out)): p.read_bytes() if p.is_file() else None for p in out.rglob("*")
    }


def check_refusal_or_acceptance(data, tmp_path: Path, capsys) -> bool:
    """Run ``uavform plan`` on ``data``; True if accepted. Asserts what a refusal must be."""
    path = tmp_path / "s.json"
    path.write_text(json.dumps(data))
    m = plan_in_process(path, tmp_path / "out", capsys)
    if m is not None:
        assert KEY.match(m["key"]), m[0]
    return m is None


@settings(
    max_examples=int(os.environ.get("UAVFORM_FUZZ_EXAMPLES", "40")),
    deadline=None,
    derandomize="UAVFORM_FUZZ_EXAMPLES" not in os.environ,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
    database=None,
)
@given(data=scenarios())
def test_every_scenario_is_refused_in_one_line_or_accepted(data, tmp_path, capsys, monkeypatch):
    calls = []

    def stand_in(scenario, world, **kwargs):
        calls.append(scenario)
        raise PlannerReached

    monkeypatch.setattr(planner.api, "plan", stand_in)
    for old in tmp_path.iterdir():  # hypothesis reuses the function's tmp_path
        _remove(old)
    accepted = check_refusal_or_acceptance(data, tmp_path, capsys)
    event("accepted" if accepted else "refused")
    assert bool(calls) == accepted  # a refusal never reached the planner


def test_the_base_scenario_is_accepted(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(planner.api, "plan", _raise_reached)
    assert check_refusal_or_acceptance(BASE, tmp_path, capsys)


def _raise_reached(*args, **kwargs):
    raise PlannerReached


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        for p in path.iterdir():
            _remove(p)
        path.rmdir()
    else:
        path.unlink()


@pytest.mark.slow
@settings(
    max_examples=8,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.filter_too_much],
    database=None,
)
@given(data=scenarios())
def test_accepted_scenarios_plan_without_an_internal_error(data, tmp_path):
    """An accepted scenario plans: it reaches (exit 0), or the planner's failure on a valid
    mission is reported as such (one line naming a UAV), never an internal error."""
    for old in tmp_path.iterdir():
        _remove(old)
    path = tmp_path / "s.json"
    path.write_text(json.dumps(data))
    try:
        load_scenario(path)
    except ScenarioError:
        assume(False)  # refused: the default suite's test covers it
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    code = "import sys; from harness.cli import main; sys.exit(main())"
    proc = subprocess.run(
        [sys.executable, "-c", code, "-q", "plan", str(path), "--out", str(tmp_path / "out")],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode in (0, 2), proc.stderr
    assert "internal error" not in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    if proc.returncode == 2:
        assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    else:
        assert (tmp_path / "out" / "plan.npz").is_file()

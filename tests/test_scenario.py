"""The scenario contract (docs/inputs.md): defaults filled in, every kind of bad input refused.

Bad input must give exit code 2 from the CLI, one line on stderr naming the file and the key,
and no output files at all.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from contract.errors import ScenarioError
from contract.scenario import scenario_to_dict
from harness.cli import main
from harness.inputs import load_scenario, scenario_from_dict
from terrain.scenario_world import WORLD_SLOT, with_world, world_of

ROOT = Path(__file__).resolve().parents[1]
SIMPLE = ROOT / "scenarios" / "simple.toml"

BASE = """
name = "t"
seed = 3
[world]
x = [0.0, 2000.0]
y = [0.0, 2000.0]
z = [0.0, 800.0]
[terrain]
kind = "flat"
[[zones]]
kind = "radar"
center = [1000.0, 1000.0]
radius = 200.0
[[uav]]
name = "lead"
start = [100.0, 100.0, 300.0]
[[uav]]
name = "w1"
start = [150.0, 100.0, 300.0]
[target]
position = [1800.0, 1800.0, 400.0]
"""


def write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_shipped_scenarios_load_with_defaults_filled():
    for path in sorted((ROOT / "scenarios").glob("*.toml")):
        s = load_scenario(path)
        assert s.name
        assert len(s.uav) >= 1
    s = load_scenario(SIMPLE)
    assert s.names == ("lead", "wingman1", "wingman2", "wingman3", "wingman4")
    # Table 1 as printed: the lead and wingman 3 share a start.
    assert s.uav[0].start == s.uav[3].start == (1500.0, 2000.0, 500.0)
    assert s.planner.dt == 0.1
    assert s.limits.separation == 20.0


def test_scenario_json_round_trip(tmp_path):
    s = load_scenario(ROOT / "scenarios" / "complex.toml")
    data = scenario_to_dict(s)
    path = tmp_path / "scenario.json"
    path.write_text(json.dumps(data))
    again = load_scenario(path)
    assert scenario_to_dict(again) == data
    np.testing.assert_array_equal(world_of(again).surface.z, world_of(s).surface.z)


def test_defaults_and_seeded_peaks_are_reproducible(tmp_path):
    text = BASE.replace('kind = "flat"', 'kind = "peaks"\ncount = 4\nheight = [50.0, 150.0]')
    a = load_scenario(write(tmp_path, text, "a.toml"))
    b = load_scenario(write(tmp_path, text, "b.toml"))
    np.testing.assert_array_equal(world_of(a).surface.z, world_of(b).surface.z)
    c = load_scenario(write(tmp_path, text.replace("seed = 3", "seed = 4"), "c.toml"))
    assert not np.array_equal(world_of(a).surface.z, world_of(c).surface.z)
    assert a.terrain.clearance == 30.0 and a.terrain.resolution == 25.0


def test_file_terrain_relative_path(tmp_path):
    heights = np.fromfunction(lambda r, c: 0.05 * c, (41, 41))
    np.save(tmp_path / "dem.npy", heights)
    text = BASE.replace('kind = "flat"', 'kind = "file"\npath = "dem.npy"')
    s = load_scenario(write(tmp_path, text))
    assert world_of(s).surface.z.max() == pytest.approx(2.0, abs=1e-6)


BAD = [
    # (id, replace-from, replace-to, the key the message must name, a word of the problem)
    ("unknown-top", 'name = "t"', 'name = "t"\ncolour = "red"', "colour", "unknown"),
    ("unknown-key", "[world]", "[world]\nw = 1.0", "[world] w", "unknown"),
    ("typo-table", "[terrain]", "[terain]", "[terain]", "unknown"),
    ("wrong-type", "x = [0.0, 2000.0]", 'x = "wide"', "[world] x", "list"),
    ("unordered-box", "x = [0.0, 2000.0]", "x = [2000.0, 0.0]", "[world] x", "ordered"),
    ("short-pair", "z = [0.0, 800.0]", "z = [0.0]", "[world] z", "2 values"),
    ("negative-radius", "radius = 200.0", "radius = -5.0", "[[zones]] #1 radius", "greater than 0"),
    ("bad-zone-kind", 'kind = "radar"', 'kind = "laser"', "[[zones]] #1 kind", "one of"),
    ("weather-no-z", 'kind = "radar"', 'kind = "weather"', "[[zones]] #1 z", "weather"),
    ("zero-dt", "[target]", "[planner]\ndt = 0.0\n[target]", "[planner] dt", "greater than 0"),
    (
        "nan-number",
        "seed = 3",
        "seed = 3\n[bounds]\ntracking_error_max = nan",
        "[bounds] tracking_error_max",
        "finite",
    ),
    ("bool-number", "radius = 200.0", "radius = true", "[[zones]] #1 radius", "number"),
    (
        "start-outside-box",
        "start = [100.0, 100.0, 300.0]",
        "start = [-100.0, 100.0, 300.0]",
        "[[uav]] #1 start",
        "outside",
    ),
    (
        "start-under-clearance",
        "start = [100.0, 100.0, 300.0]",
        "start = [100.0, 100.0, 10.0]",
        "[[uav]] #1 start",
        "clearance",
    ),
    (
        "target-in-zone",
        "position = [1800.0, 1800.0, 400.0]",
        "position = [1000.0, 1000.0, 100.0]",
        "[target] position",
        "inside zone #1",
    ),
    ("no-target", "[target]\nposition = [1800.0, 1800.0, 400.0]", "", "[target]", "missing"),
    (
        "slots-mismatch",
        "[target]",
        '[formation]\nshape = "custom"\nslots = [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]\n[target]',
        "[formation] slots",
        "2 slots for 1 wingmen",
    ),
    ("duplicate-name", 'name = "w1"', 'name = "lead"', "[[uav]] #2 name", "duplicate"),
    ("missing-start", "start = [150.0, 100.0, 300.0]", "", "[[uav]] #2 start", "missing"),
    (
        "file-missing",
        'kind = "flat"',
        'kind = "file"\npath = "nope.npy"',
        "[terrain] path",
        "no such file",
    ),
    (
        "radar-with-z",
        "radius = 200.0",
        "radius = 200.0\nz = [0.0, 10.0]",
        "[[zones]] #1 z",
        "not read",
    ),
    ("bad-seed-type", "seed = 3", "seed = 3.5", "seed", "integer"),
]


@pytest.mark.parametrize(("case", "old", "new", "key", "word"), BAD, ids=[b[0] for b in BAD])
def test_bad_input_exit_2_one_line_no_files(tmp_path, capsys, case, old, new, key, word):
    assert old in BASE, case
    path = write(tmp_path, BASE.replace(old, new, 1))
    out = tmp_path / "out"
    code = main(["plan", str(path), "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1, err
    assert str(path) in err and key in err and word in err, err
    assert "Traceback" not in err
    assert not out.exists()
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.key == key


def test_not_toml_and_not_text(tmp_path, capsys):
    for name, payload in (
        ("broken.toml", b"[world\nx = 1"),
        ("binary.toml", b"\x89PNG\r\n\x1a\n\xff\xfe\x00"),
    ):
        path = tmp_path / name
        path.write_bytes(payload)
        out = tmp_path / f"out-{name}"
        assert main(["plan", str(path), "--out", str(out)]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and str(path) in err
        assert ("TOML" in err) or ("text" in err)
        assert not out.exists()


def test_missing_file_and_directory(tmp_path, capsys):
    assert main(["plan", str(tmp_path / "absent.toml")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["plan", str(tmp_path)]) == 2
    assert "directory" in capsys.readouterr().err


def test_bad_dem_contents(tmp_path):
    np.save(tmp_path / "dem.npy", np.array([1.0, 2.0, np.nan]))
    text = BASE.replace('kind = "flat"', 'kind = "file"\npath = "dem.npy"')
    with pytest.raises(ScenarioError, match=r"\[terrain\] path.*2-D"):
        load_scenario(write(tmp_path, text))
    np.save(tmp_path / "dem.npy", np.full((5, 5), np.inf))
    with pytest.raises(ScenarioError, match="finite"):
        load_scenario(write(tmp_path, text))


def test_debug_shows_traceback(tmp_path, capsys):
    path = write(tmp_path, BASE.replace("[world]", "[world]\nw = 1.0"))
    assert main(["--debug", "plan", str(path)]) == 2
    assert "Traceback" in capsys.readouterr().err


def test_scenario_from_dict_matches_file():
    data = tomllib.loads(SIMPLE.read_text())
    s = scenario_from_dict(data)
    assert scenario_to_dict(s) == scenario_to_dict(load_scenario(SIMPLE))


def test_with_world_keeps_the_terrain_across_seeds(tmp_path):
    text = BASE.replace('kind = "flat"', 'kind = "peaks"\ncount = 4\nheight = [50.0, 150.0]')
    base = load_scenario(write(tmp_path, text))
    rebuilt = base.replace(seed=base.seed + 1)
    assert not np.array_equal(world_of(rebuilt).surface.z, world_of(base).surface.z)
    kept = with_world(base.replace(seed=base.seed + 1), world_of(base))
    assert kept.seed == base.seed + 1 and world_of(kept) is world_of(base)


def test_world_of_builds_once_and_a_copy_builds_its_own(tmp_path):
    s = load_scenario(write(tmp_path, BASE))
    assert world_of(s) is world_of(s)  # cached on the instance
    assert world_of(s.replace()) is not world_of(s)  # derived data: replace() drops it


def test_the_key_reader_checks_keys_and_the_loader_checks_the_terrain_too(tmp_path):
    """contract.scenario.read_scenario needs no terrain: a start under the clearance floor passes it;
    harness.inputs.load_scenario (uavform.load_scenario) builds the world and refuses it."""
    import uavform
    from contract.scenario import read_scenario

    path = write(
        tmp_path, BASE.replace("start = [150.0, 100.0, 300.0]", "start = [150.0, 100.0, 10.0]")
    )
    s = read_scenario(path)
    assert WORLD_SLOT not in vars(s)  # nothing was built
    with pytest.raises(
        ScenarioError, match=r"s\.toml: \[\[uav\]\] #2 start: .* under the clearance"
    ):
        load_scenario(path)
    assert uavform.load_scenario is load_scenario

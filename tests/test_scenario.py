"""The scenario contract (docs/inputs.md): defaults filled in, every kind of bad input refused.

Bad input must give exit code 2 from the CLI, one line on stderr naming the file and the key,
and no output files at all.
"""

from __future__ import annotations

import dataclasses
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from contract.errors import ScenarioError
from contract.scenario import scenario_to_dict
from harness.cli import main
from harness.setup import load_scenario, load_setup, scenario_from_dict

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
    again = load_setup(path, airframe=False)
    assert scenario_to_dict(again.scenario) == data
    built = load_setup(s, airframe=False)
    np.testing.assert_array_equal(again.world.surface.z, built.world.surface.z)


def test_defaults_and_seeded_peaks_are_reproducible(tmp_path):
    text = BASE.replace('kind = "flat"', 'kind = "peaks"\ncount = 4\nheight = [50.0, 150.0]')
    a = load_setup(write(tmp_path, text, "a.toml"), airframe=False)
    b = load_setup(write(tmp_path, text, "b.toml"), airframe=False)
    np.testing.assert_array_equal(a.world.surface.z, b.world.surface.z)
    c = load_setup(write(tmp_path, text.replace("seed = 3", "seed = 4"), "c.toml"), airframe=False)
    assert not np.array_equal(a.world.surface.z, c.world.surface.z)
    assert a.scenario.terrain.clearance == 30.0 and a.scenario.terrain.resolution == 25.0


def test_file_terrain_relative_path(tmp_path):
    heights = np.fromfunction(lambda r, c: 0.05 * c, (41, 41))
    np.save(tmp_path / "dem.npy", heights)
    text = BASE.replace('kind = "flat"', 'kind = "file"\npath = "dem.npy"')
    setup = load_setup(write(tmp_path, text), airframe=False)
    assert setup.world.surface.z.max() == pytest.approx(2.0, abs=1e-6)


BAD = [
    # (id, replace-from, replace-to, the key the message must name, a word of the problem)
    ("unknown-top", 'name = "t"', 'name = "t"\ncolour = "red"', "colour", "unknown"),
    ("unknown-key", "[world]", "[world]\nw = 1.0", "[world] w", "unknown"),
    ("typo-table", "[terrain]", "[terain]", "[terain]", "unknown"),
    ("wrong-type", "x = [0.0, 2000.0]", 'x = "wide"', "[world] x", "list"),
    ("unordered-box", "x = [0.0, 2000.0]", "x = [2000.0, 0.0]", "[world] x", "ordered"),
    ("short-pair", "z = [0.0, 800.0]", "z = [0.0]", "[world] z", "2 values"),
    (
        "negative-radius",
        "radius = 200.0",
        "radius = -5.0",
        "[[zones]] #1 radius",
        "0 < radius <= 1e7 m",
    ),
    ("bad-zone-kind", 'kind = "radar"', 'kind = "laser"', "[[zones]] #1 kind", "one of"),
    ("weather-no-z", 'kind = "radar"', 'kind = "weather"', "[[zones]] #1 z", "weather"),
    (
        "zero-dt",
        "[target]",
        "[planner]\ndt = 0.0\n[target]",
        "[planner] dt",
        "outside the physical range 0 < dt",
    ),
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


def test_a_setup_keeps_its_world_under_another_scenario(tmp_path):
    """A campaign run's scenario (another seed) flies over its base setup's terrain; built anew
    from that seed, the seeded terrain differs. Nothing is cached on the frozen Scenario."""
    text = BASE.replace('kind = "flat"', 'kind = "peaks"\ncount = 4\nheight = [50.0, 150.0]')
    base = load_setup(write(tmp_path, text), airframe=False)
    other = base.scenario.replace(seed=base.scenario.seed + 1)
    rebuilt = load_setup(other, airframe=False)
    assert not np.array_equal(rebuilt.world.surface.z, base.world.surface.z)
    kept = base.with_scenario(other)
    assert kept.scenario.seed == other.seed and kept.world is base.world
    assert vars(base.scenario).keys() == {f.name for f in dataclasses.fields(base.scenario)}


def test_the_key_reader_checks_keys_and_the_loader_checks_the_terrain_too(tmp_path):
    """contract.scenario.read_scenario needs no terrain: a start under the clearance floor passes it;
    harness.setup.load_scenario (uavform.load_scenario) builds the world and refuses it, and
    neither imports MuJoCo."""
    import uavform
    from contract.scenario import read_scenario

    path = write(
        tmp_path, BASE.replace("start = [150.0, 100.0, 300.0]", "start = [150.0, 100.0, 10.0]")
    )
    read_scenario(path)  # the keys alone: nothing built
    with pytest.raises(
        ScenarioError, match=r"s\.toml: \[\[uav\]\] #2 start: .* under the clearance"
    ):
        load_scenario(path)
    assert uavform.load_scenario is load_scenario


def test_loading_a_scenario_imports_no_mujoco():
    """The one loader stops short of the airframe for ``load_scenario``: MuJoCo is imported
    by the airframe's check (``load_setup``) and the stages that fly, never by loading."""
    import subprocess
    import sys

    code = (
        "import sys; import uavform; s = uavform.load_scenario(sys.argv[1]); "
        "assert 'mujoco' not in sys.modules, 'mujoco imported'; "
        "setup = uavform.load_setup(sys.argv[1]); "
        "assert 'mujoco' in sys.modules and setup.airframe is not None; print(s.name)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, str(SIMPLE)], capture_output=True, text=True, cwd=ROOT
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "simple"

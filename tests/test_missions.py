"""``uavform missions``: the generator of feasible missions (harness/missions, docs/missions.md).

Every kind generates on seeds outside the judged 1000-1016, loads through the one loader with
its airframe, passes its feasibility checks, and gives the same bytes twice; the gates' gap is
recomputed from the zones (1.3-3 x the formation's width, the width from the slots' closed
form); a closed gate, a start in a zone and a target in the repulsion band fail the check; the
corridor search agrees with the closed form of a gap between two cylinders; the CLI refuses
to overwrite and ``check`` exits 1 on an infeasible file.
"""

from __future__ import annotations

import copy
import json
import math
import tomllib

import numpy as np
import pytest

from contract.world import WorldBox, Zone
from harness.cli_guard import OneLineParser
from harness.missions import (
    KINDS,
    MissionError,
    feasibility,
    generate,
    parse_spec,
    read_mission,
    write_mission,
)
from harness.missions.corridor import corridor
from harness.missions.formation import extent_of
from harness.missions.toml_out import dumps
from harness.progress import StageProgress
from harness.setup import load_setup
from terrain.world import build_world

SEEDS = (3,)  # the fast set: one seed of each kind (none in the judged 1000-1016)
SLOW_SEEDS = tuple(range(20, 30))
assert not set(SEEDS + SLOW_SEEDS) & set(range(1000, 1017))  # the judged seeds stay untuned


def test_kinds_are_the_issues():
    assert set(KINDS) >= {"open", "peaks", "dem", "gates", "ceiling", "climb", "corners", "scale",
                          "crowd", "heading", "near_target", "wind"}  # fmt: skip


@pytest.mark.parametrize("kind", KINDS)
def test_each_kind_loads_is_feasible_and_deterministic(kind, tmp_path):
    for seed in SEEDS:
        m = generate(kind, seed)
        assert m.name == f"gen-{kind}-{seed}" and m.tag["kind"] == kind and m.tag["seed"] == seed
        again = generate(kind, seed)
        assert again.text() == m.text() and again.tag_text() == m.tag_text()
        assert again.files == m.files
        paths = write_mission(tmp_path / kind, m)
        scenario = paths[-1]
        assert scenario.read_text().startswith(f"# {m.name}: a generated mission")
        setup = load_setup(scenario)  # the one loader, the airframe and the controller included
        assert setup.airframe is not None and setup.scenario.name == m.name
        assert tomllib.loads(scenario.read_text()) == m.scenario
        report = feasibility(read_mission(scenario), airframe=True)
        assert report.ok, report.first_failure()
        assert json.loads(paths[-2].read_text()) == m.tag


@pytest.mark.slow
@pytest.mark.parametrize("kind", KINDS)
def test_each_kind_on_more_seeds(kind):
    for seed in SLOW_SEEDS:
        m = generate(kind, seed)
        assert feasibility(m).ok


def test_a_dem_mission_moves_with_its_folder(tmp_path):
    m = generate("dem", 4)
    assert m.scenario["terrain"]["path"] == f"{m.name}.tif" and set(m.files) == {f"{m.name}.tif"}
    write_mission(tmp_path / "a", m)
    (tmp_path / "a").rename(tmp_path / "b")
    assert feasibility(read_mission(tmp_path / "b" / f"{m.name}.toml")).ok


def _herringbone_width(formation: dict, wingmen: int) -> float:
    """The closed form: the j-th wingman of an arm j spacing along it, the arms angle_deg apart."""
    arm = math.ceil(wingmen / 2)
    return 2.0 * arm * formation["spacing"] * math.sin(math.radians(formation["angle_deg"] / 2))


@pytest.mark.parametrize("seed", [0, 1, 2, 5, 8])
def test_the_gates_gap_is_1_3_to_3_widths(seed):
    m = generate("gates", seed)
    s = m.scenario
    width = _herringbone_width(s["formation"], len(s["uav"]) - 1)
    for wall in m.tag["params"]["walls"]:
        a, b = (s["zones"][wall["zones"][wall["gate"] + k]] for k in (0, 1))
        gap = math.dist(a["center"], b["center"]) - a["radius"] - b["radius"]
        assert 1.3 <= gap / width <= 3.0
    walls = len(m.tag["params"]["walls"])
    assert all(m.tag["feasibility"][f"wall{k + 1}_only_way"]["ok"] for k in range(walls))


def _closed_gate(m):
    s = copy.deepcopy(m.scenario)
    wall = m.tag["params"]["walls"][0]
    a, b = (s["zones"][wall["zones"][wall["gate"] + k]] for k in (0, 1))
    mid = [(a["center"][i] + b["center"][i]) / 2 for i in (0, 1)]
    s["zones"].append(dict(a, center=mid, radius=math.dist(a["center"], b["center"]) / 2))
    return type(m)(m.kind, m.seed, s, m.tag, m.files)


def test_a_closed_gate_fails_the_check():
    m = generate("gates", 6)
    assert feasibility(m).ok
    report = feasibility(_closed_gate(m))
    assert not report.ok
    assert "corridor" in {c.name for c in report.failures}


def test_a_narrowed_gate_fails_its_ratio():
    """The gate's two cylinders grown until the gap is 1.2 widths: still sealed, too narrow."""
    m = generate("gates", 6)
    s = copy.deepcopy(m.scenario)
    wall = m.tag["params"]["walls"][0]
    a, b = (s["zones"][wall["zones"][wall["gate"] + k]] for k in (0, 1))
    width = _herringbone_width(s["formation"], len(s["uav"]) - 1)
    gap = math.dist(a["center"], b["center"]) - a["radius"] - b["radius"]
    a["radius"] += (gap - 1.2 * width) / 2
    b["radius"] += (gap - 1.2 * width) / 2
    failed = {c.name for c in feasibility(type(m)(m.kind, m.seed, s, m.tag, m.files)).failures}
    assert "wall1_gap_ratio" in failed and "wall1_sealed" not in failed, failed


def test_a_start_in_a_zone_and_a_target_in_the_band_fail():
    m = next(
        m
        for m in map(lambda k: generate("near_target", k), range(5, 40))
        if m.tag["params"]["obstacle"] != "terrain"
    )  # a zone beside it, flat ground at 0 m
    s = copy.deepcopy(m.scenario)
    zone, box = s["zones"][0], s["world"]
    c, t = np.array(zone["center"]), np.array(s["target"]["position"][:2])
    inside = [c + f * zone["radius"] * (t - c) / np.linalg.norm(t - c) for f in (0.9, 0.6, 0.3, 0)]
    xy = next(
        p for p in inside if box["x"][0] < p[0] < box["x"][1] and box["y"][0] < p[1] < box["y"][1]
    )
    s["uav"][0]["start"] = [*map(float, xy), 20.0 if zone["kind"] == "radar" else 50.0]
    first = feasibility(type(m)(m.kind, m.seed, s, m.tag, m.files))
    assert not first.ok and first.failures[0].name == "loads" and "zone" in first.failures[0].value
    s = copy.deepcopy(m.scenario)
    s["target"]["position"][2] = 30.0 + 40.0  # half the band (80 m) over the clearance
    second = feasibility(type(m)(m.kind, m.seed, s, m.tag, m.files))
    assert not second.ok and second.failures[0].name == "target_clear"  # the generator's own


def test_near_target_is_about_the_bands_edge_and_inside_it():
    gaps = [generate("near_target", seed).tag["feasibility"]["near"]["value"] for seed in range(12)]
    assert all(0.5 * 80.0 - 0.2 <= g <= 1.25 * 80.0 + 0.2 for g in gaps)  # d_safe 80 m at 20 m
    assert any(g < 80.0 for g in gaps)  # some inside the band (goal_aware reaches them)


def test_the_corridor_search_meets_the_closed_form_of_a_gap():
    """Two cylinders of radius 50 m with a 100 m gap between their surfaces across a box: a
    tube of radius r passes when 2 r < 100 m (less the search's grid), never when 2 r > 100 m."""
    box = WorldBox(x=(0.0, 600.0), y=(-220.0, 220.0), z=(0.0, 100.0))
    zones = tuple(Zone("weather", (300.0, y), 50.0, (-10.0, 110.0)) for y in (-100.0, 100.0))
    far = tuple(Zone("weather", (300.0, y), 65.0, (-10.0, 110.0)) for y in (-200.0, 200.0))
    world = build_world(box, _flat(), zones + far, np.random.default_rng(0))
    a, b = (50.0, 0.0, 50.0), (550.0, 0.0, 50.0)
    inner = WorldBox(x=box.x, y=box.y, z=(45.0, 55.0))
    passes = corridor(world, inner, a, b, 40.0)
    assert passes.found and passes.least_gap >= 40.0 and passes.cell == 0.0  # the straight line
    bent = corridor(world, inner, (50.0, 150.0, 50.0), (550.0, -150.0, 50.0), 40.0)
    assert bent.found and bent.least_gap >= 40.0 and bent.length > 500.0
    assert not corridor(world, inner, a, b, 51.0).found


def _flat():
    from contract.world import TerrainSpec

    return TerrainSpec(kind="flat", base=-1000.0, clearance=0.0, resolution=20.0)


def test_extents_match_the_slots_closed_forms():
    e = extent_of({"shape": "herringbone", "spacing": 50.0, "angle_deg": 120.0}, 4)
    assert math.isclose(e.cross_radius, 100.0 * math.sin(math.radians(60.0)))
    assert math.isclose(e.reach, 100.0) and math.isclose(e.least, 50.0)
    assert math.isclose(e.bound, 2.0) and math.isclose(e.width, 2 * e.cross_radius)
    line = extent_of({"shape": "custom", "slots": [[0, -40, 0], [0, 40, 0], [0, -80, 0]]}, 3)
    assert (line.cross_radius, line.least, line.spacing) == (80.0, 40.0, 40.0)
    assert math.isclose(line.bound, 1.6)
    big = extent_of({"shape": "herringbone", "spacing": 400.0}, 2)
    assert big.bound == 8.0  # min(8 m, 4 % of 400 m)


def test_the_written_bound_is_the_issues():
    for kind, seed in (("crowd", 1), ("crowd", 2), ("scale", 3), ("open", 4)):
        m = generate(kind, seed)
        s = m.scenario
        e = extent_of(s["formation"], len(s["uav"]) - 1)
        assert s["bounds"]["formation_error_max"] == round(min(8.0, 0.04 * e.spacing), 3)


def test_parse_spec():
    assert parse_spec("gen:gates:1000-1002") == [("gates", 1000), ("gates", 1001), ("gates", 1002)]
    assert parse_spec("gen:dem:5") == [("dem", 5)]
    assert parse_spec("gen:near_target:1,4-5") == [("near_target", s) for s in (1, 4, 5)]
    assert len(parse_spec("gen:all:1000-1016")) == 17 * len(KINDS)
    for bad in ("gates:1-2", "gen:gates:", "gen:nope:1", "gen:gates:5-1", "gen:gates:1-"):
        with pytest.raises(MissionError):
            parse_spec(bad)


def test_the_toml_writer_reads_back_exactly():
    d = {"name": "a \"b\" ü", "seed": 3, "world": {"x": [0.1 + 0.2, 1e-05], "flag": True},
         "terrain": {"peaks": [{"x": 1.0, "y": -2.5}], "origin": {"lat": 36.1}},
         "uav": [{"name": "lead", "start": [1.0, 2.0, 3.0]}, {"name": "w", "start": [0.0, 0, 5]}]}  # fmt: skip
    assert tomllib.loads(dumps(d)) == d


def _cli(argv: list[str]) -> int:
    from harness import cli_missions

    parser = OneLineParser(prog="uavform")
    cli_missions.add_parser(parser.add_subparsers(dest="command", required=True))
    return cli_missions.run(parser.parse_args(argv), StageProgress(enabled=False, tty=False))


def test_the_cli_writes_refuses_to_overwrite_and_checks(tmp_path, capsys):
    out = tmp_path / "m"
    assert _cli(["missions", "generate", "--kind", "open", "--seed", "40", "--count", "2",
                 "--out", str(out)]) == 0  # fmt: skip
    names = sorted(p.name for p in out.iterdir())
    assert names == ["gen-open-40.json", "gen-open-40.toml", "gen-open-41.json", "gen-open-41.toml"]
    before = {p: p.read_bytes() for p in out.iterdir()}
    capsys.readouterr()
    assert _cli(["missions", "generate", "--kind", "open", "--seed", "41", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "gen-open-41.toml: exists" in err
    assert {p: p.read_bytes() for p in out.iterdir()} == before
    assert _cli(["missions", "check", str(out)]) == 0
    bad = out / "gen-open-41.toml"
    data = tomllib.loads(bad.read_text())
    data["target"]["position"][2] = data["world"]["z"][0] + 31.0  # 1 m over the clearance
    bad.write_text(dumps(data))
    capsys.readouterr()
    assert _cli(["missions", "check", str(out)]) == 1
    assert "gen-open-41.toml: FAIL" in capsys.readouterr().out


def test_the_cli_refuses_an_unknown_kind_in_one_line(tmp_path, capsys):
    assert _cli(["missions", "generate", "--kind", "nope", "--seed", "1", "--out",
                 str(tmp_path)]) == 2  # fmt: skip
    assert capsys.readouterr().err.count("\n") == 1


def test_uavform_has_the_missions_command(tmp_path, capsys):
    from harness import cli

    if cli.main(["missions", "--help"]) != 0:
        pytest.skip("harness/cli.py does not register cli_missions yet (the lead's two lines)")
    assert cli.main(["-q", "missions", "generate", "--kind", "wind", "--seed", "9", "--out",
                     str(tmp_path)]) == 0  # fmt: skip
    assert cli.main(["-q", "missions", "check", str(tmp_path / "gen-wind-9.toml")]) == 0


def test_a_mission_file_is_found_by_its_tag(tmp_path):
    (tmp_path / "x.toml").write_text("name = 'x'\n")
    with pytest.raises(MissionError, match="no mission in it"):
        from harness.missions import scenario_files

        scenario_files([tmp_path])
    with pytest.raises(MissionError, match="no such file"):
        read_mission(tmp_path / "x.toml")

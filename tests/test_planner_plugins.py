"""Planners as plug-ins: found by name, checked, flown and scored like the built-ins, and
recorded in plan.npz; ``uavform compare`` puts planners side by side."""

from __future__ import annotations

import csv
import json
import textwrap
from importlib.metadata import EntryPoint
from pathlib import Path

import numpy as np
import pytest

from harness.cli import main
from harness.setup import load_scenario
from planner import plugins
from planner.api import PlanningError
from terrain.scenario_world import build_scenario_world

ROOT = Path(__file__).resolve().parents[1]
SMALL = ROOT / "scenarios" / "small.toml"
# The README's user planner: every UAV on a straight line to the target, at rest at both ends.
USER_PLANNER = textwrap.dedent(
    """
    import numpy as np

    from planner.plugins import make_plan


    def plan(scenario, world):
        start = scenario.starts  # (U, 3) m, the leader first
        goal = np.asarray(scenario.target.position)
        speed = 0.5 * scenario.limits.v_horizontal  # m/s
        duration = np.linalg.norm(goal - start[0]) / speed
        t = np.arange(0.0, duration + 20.0, scenario.planner.dt)
        s = np.clip(t / duration, 0.0, 1.0)[None, :, None]
        s = s * s * (3.0 - 2.0 * s)  # smoothstep: at rest at both ends
        p = start[:, None, :] + s * (goal - start[0])
        lo, hi = scenario.world.lo, scenario.world.hi
        return make_plan(scenario, t, np.clip(p, lo, hi))


    def not_a_plan(scenario, world):
        return {"p": 0}


    def boastful(scenario, world):
        import dataclasses

        made = plan(scenario, world)
        claim = {"planner": "uavform", "version": "99.0", "qp_fallbacks": 0, "odd": {1, 2}}
        return dataclasses.replace(made, provenance=claim)
    """
)


@pytest.fixture(scope="module")
def user_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("plugin") / "straight.py"
    path.write_text(USER_PLANNER)
    return path


def test_plugin_from_a_file_is_flown_and_scored_through_the_cli(user_file, tmp_path):
    out = tmp_path / "run"
    code = main(["-q", "run", str(SMALL), "--out", str(out), "--no-video", "--planner",
                 f"{user_file}:plan"])  # fmt: skip
    assert code in (0, 1)  # scored: every bound held, or one failed (its files still written)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["planner"]["planner"] == f"{user_file}:plan"
    assert metrics["planner"]["remedies"] is None
    assert "tracking_error_max" in metrics and metrics["bounds"]
    with np.load(out / "plan.npz") as data:
        prov = json.loads(str(data["provenance"]))
        p = data["p"]
    assert prov["planner"] == f"{user_file}:plan" and prov["version"]
    s = load_scenario(SMALL)
    # the plan is the user's: the straight line from the leader's start to the target
    np.testing.assert_allclose(p[0, -1], s.target.position, atol=1e-9)
    assert f"`{user_file}:plan`" in (out / "report.md").read_text()


def test_builtin_names_set_the_method_and_are_recorded(tmp_path):
    s = load_scenario(SMALL)
    paper = plugins.load_planner("paper")
    assert plugins.with_planner(s, paper).planner.method == "paper"
    assert plugins.with_planner(s, plugins.load_planner("uavform")) is s
    assert plugins.provenance(paper, plugins.with_planner(s, paper))["remedies"] == {
        k: False for k in plugins.provenance(paper, s)["remedies"]
    }


def test_entry_point_planners_are_found_by_name(monkeypatch, user_file):
    monkeypatch.syspath_prepend(str(user_file.parent))
    fake = [EntryPoint("straight", "straight:plan", plugins.GROUP)]
    monkeypatch.setattr(
        plugins, "entry_points", lambda group: fake if group == plugins.GROUP else []
    )
    found = plugins.load_planner("straight")
    assert found.target == "straight:plan" and found.method is None
    s = load_scenario(SMALL)
    pl = plugins.plan_with(found, s, build_scenario_world(s))
    assert pl.provenance["planner"] == "straight" and pl.provenance["target"] == "straight:plan"
    with pytest.raises(plugins.PlannerNotFound, match=r"no planner 'nope' \(known: .*straight"):
        plugins.load_planner("nope")


def test_bad_plugins_are_refused_with_their_name(user_file):
    s = load_scenario(SMALL)
    with pytest.raises(plugins.PlannerNotFound, match="has no function 'missing'"):
        plugins.load_planner(f"{user_file}:missing")
    with pytest.raises(plugins.PlannerNotFound, match="no such file"):
        plugins.load_planner("/no/such/file.py:plan")
    bad = plugins.load_planner(f"{user_file}:not_a_plan")
    with pytest.raises(PlanningError, match="returned dict, not a Plan"):
        plugins.plan_with(bad, s, build_scenario_world(s))


def test_compare_writes_one_table_for_planners_and_remedy_sets(user_file, tmp_path):
    out = tmp_path / "cmp"
    code = main(["-q", "compare", str(SMALL), "--planner", "uavform", "--planner",
                 f"{user_file}:plan", "--set", "planner.remedies.jerk_bound=false",
                 "--out", str(out)])  # fmt: skip
    assert code in (0, 1)
    rows = list(csv.DictReader((out / "compare.csv").open()))
    assert [r["variant"] for r in rows] == [
        "uavform",
        f"{user_file}:plan",
        "scenario's[jerk_bound=false]",
    ]
    assert all(r["scenario"] == "small" and float(r["plan_s"]) > 0 for r in rows)
    for r in rows:  # each cell's numbers are those of its own metrics.json
        label = "".join(c if c.isalnum() or c in "-_=." else "_" for c in r["variant"])
        m = json.loads((out / "cells" / f"small--{label}" / "metrics.json").read_text())
        assert float(r["mission_time"]) == pytest.approx(m["mission_time"], rel=1e-5)
    table = (out / "compare.md").read_text()
    assert table.count("\n") == 2 + len(rows) and (out / "compare.png").stat().st_size > 0


def test_a_plugins_own_provenance_is_kept_beside_and_never_replaces_the_harness(user_file):
    """What a plug-in's plan says of itself is recorded under ``reported``; its name, target
    and version are the ones the harness found, whatever it claims."""
    found = plugins.load_planner(f"{user_file}:boastful")
    s = load_scenario(SMALL)
    prov = plugins.plan_with(found, s, build_scenario_world(s)).provenance
    assert prov["planner"] == f"{user_file}:boastful" and prov["version"] != "99.0"
    assert prov["reported"]["planner"] == "uavform" and prov["reported"]["qp_fallbacks"] == 0
    assert prov["reported"]["odd"] == "{1, 2}"  # not JSON: kept in words
    json.dumps(prov)  # plan.npz writes it

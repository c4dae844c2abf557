"""The two built-in methods: ``paper`` (as printed) and ``uavform`` (remedies as switches).

Measured with the planner itself: the paper's method stalls in the trap's U (a dead zone of the
potential field), ``uavform`` escapes it; with every remedy off ``uavform`` plans what ``paper``
plans; each remedy alone changes the plan of a scenario where it acts.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from contract.planning import Remedies
from harness.setup import load_scenario
from planner import plan
from terrain.scenario_world import build_scenario_world
from tests.test_remedies_reproduced import REPRODUCED

ROOT = Path(__file__).resolve().parents[1]


def planned(s):
    return plan(s, build_scenario_world(s))


def with_planner(s, **changes):
    return s.replace(planner=dataclasses.replace(s.planner, **changes))


@pytest.fixture(scope="module")
def trap():
    return load_scenario(ROOT / "scenarios" / "trap.toml")


@pytest.fixture(scope="module")
def paper_trap(trap):
    # 900 s: the leader slows into the U (its mouth 700 m from the start) and comes to rest at
    # its bottom wall after about 750 s
    s = with_planner(trap, method="paper", t_max=900.0)
    return s, plan(s, build_scenario_world(s))


def test_paper_method_stalls_in_the_trap(paper_trap):
    _, pl = paper_trap
    assert not pl.reached
    lead = pl.p[0]
    # inside the U (its arms reach back to x = 900, its bottom wall's face is at x = 1210), on
    # its axis, and at rest: attraction and repulsion cancel there
    assert 900.0 < lead[-1, 0] < 1210.0 and abs(lead[-1, 1] - 1000.0) < 5.0
    late = pl.t > pl.t[-1] - 150.0
    assert np.ptp(lead[late, 0]) < 2.0
    assert np.linalg.norm(pl.v[0, -1]) < 0.1
    assert pl.provenance["method"] == "paper" and not any(pl.provenance["remedies"].values())


def test_uavform_method_escapes_the_trap(trap):
    pl = plan(trap, build_scenario_world(trap))
    assert pl.reached
    assert np.linalg.norm(pl.p[0, -1] - np.array(trap.target.position)) <= trap.planner.arrive_tol
    assert pl.provenance["method"] == "uavform"
    assert pl.provenance["remedies"] == dataclasses.asdict(Remedies())


def test_every_remedy_off_is_the_paper_method(trap):
    short = with_planner(trap, t_max=80.0)
    paper = planned(with_planner(short, method="paper"))
    bare = planned(with_planner(short, remedies=Remedies.none()))
    assert paper.p.shape == bare.p.shape
    np.testing.assert_allclose(bare.p, paper.p, rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(bare.v, paper.v, rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(bare.target, paper.target, rtol=0.0, atol=1e-9)


@pytest.fixture(scope="module")
def simple_short():
    # The simple scenario's first minute: the coincident start of lead and wingman3 (the
    # repulsion inside A), wingman4 2 km from its slot (the speed limit), slots behind the
    # leader outside the box (their relocation), the leader's start (guide, wait, frame).
    s = load_scenario(ROOT / "scenarios" / "simple.toml")
    s = with_planner(s, t_max=60.0)
    return s, plan(s, build_scenario_world(s))


@pytest.fixture(scope="module")
def behind():
    # a wingman 400 m behind the leader: the formation_wait remedy holds the leader's reference
    from harness.setup import scenario_from_dict

    s = scenario_from_dict(
        {
            "name": "behind",
            "world": {"x": [0.0, 3000.0], "y": [0.0, 3000.0], "z": [0.0, 600.0]},
            "uav": [
                {"name": "lead", "start": [600.0, 1500.0, 300.0]},
                {"name": "w1", "start": [200.0, 1500.0, 300.0]},
            ],
            "target": {"position": [2500.0, 1500.0, 300.0]},
            "formation": {"spacing": 50.0},
            "planner": {"t_max": 60.0},
        }
    )
    return s, plan(s, build_scenario_world(s))


@pytest.fixture(scope="module")
def trap_short(trap):
    # the trap's first 300 s: the guide path turns the leader at the U's corner (the
    # simple scenario's leader flies straight, where a smoothed frame is the direct one)
    s = with_planner(trap, t_max=300.0)
    return s, plan(s, build_scenario_world(s))


# the remedies of the generated missions' failure classes are flipped, each on a mission that
# reproduces its class, by tests/test_remedies_reproduced.py
@pytest.mark.parametrize(
    "remedy", [f.name for f in dataclasses.fields(Remedies) if f.name not in REPRODUCED]
)
def test_each_remedy_alone_changes_the_plan(simple_short, behind, trap_short, remedy):
    where = {"formation_wait": behind, "frame_smoothing": trap_short}
    s, base = where.get(remedy, simple_short)
    default = getattr(Remedies(), remedy)
    flipped = dataclasses.replace(Remedies(), **{remedy: not default})
    pl = planned(with_planner(s, remedies=flipped))
    n = min(pl.p.shape[1], base.p.shape[1])
    assert np.abs(pl.p[:, :n] - base.p[:, :n]).max() > 0.01, remedy
    assert pl.provenance["remedies"][remedy] is (not default)


def test_remedies_key_is_read_and_checked():
    from contract.errors import ScenarioError
    from harness.setup import scenario_from_dict

    base = {
        "name": "keys",
        "world": {"x": [0.0, 1000.0], "y": [0.0, 1000.0], "z": [0.0, 500.0]},
        "uav": [{"name": "lead", "start": [100.0, 500.0, 200.0]}],
        "target": {"position": [900.0, 500.0, 200.0]},
    }
    s = scenario_from_dict({**base, "planner": {"remedies": {"guide_path": False}}})
    assert s.planner.remedies.guide_path is False and s.planner.remedies.jerk_bound is True
    assert s.planner.active == s.planner.remedies
    paper = scenario_from_dict({**base, "planner": {"method": "paper"}})
    assert paper.planner.active == Remedies.none()
    with pytest.raises(ScenarioError, match="remedies guide"):
        scenario_from_dict({**base, "planner": {"remedies": {"guide": False}}})
    with pytest.raises(ScenarioError, match="method"):
        scenario_from_dict({**base, "planner": {"method": "apf"}})


@pytest.mark.slow
def test_paper_method_run_in_the_trap_is_written_and_scored_exit_1(tmp_path):
    import json

    from harness.cli import main

    text = (ROOT / "scenarios" / "trap.toml").read_text().replace("t_max = 1500.0", "t_max = 900.0")
    path = tmp_path / "trap.toml"
    path.write_text(text)
    out = tmp_path / "run"
    code = main(["-q", "run", str(path), "--out", str(out), "--no-video", "--planner", "paper"])
    assert code == 1  # done, a bound failed: the leader did not reach the target
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["leader_reached"] is False
    arrival = next(b for b in metrics["bounds"] if b["name"] == "planned_arrival_error")
    assert arrival["pass"] is False and arrival["value"] > 900.0  # stalled 1 km short
    assert metrics["planner"]["method"] == "paper"
    scenario = json.loads((out / "scenario.json").read_text())
    assert scenario["planner"]["method"] == "paper"  # the scenario as run
    assert "method `paper`, remedies on: none" in (out / "report.md").read_text()

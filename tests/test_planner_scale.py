"""Defaults that scale: the planner's lengths follow the scenario's separation, and a small
world whose numbers conflict is refused at load time with the key named."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from contract.errors import ScenarioError
from contract.planning import SCALED, Limits, PlannerParams
from harness.setup import scenario_from_dict
from planner import plan
from planner.formation import slots
from planner.kernel_frame import rotation as _rotation
from terrain.scenario_world import build_scenario_world


def tiny(**changes):
    """A 300 m world, 15 m spacing, 5 m separation (a tiny world)."""
    data = {
        "name": "tiny",
        "world": {"x": [0.0, 300.0], "y": [0.0, 300.0], "z": [0.0, 100.0]},
        "terrain": {"kind": "flat", "clearance": 10.0, "resolution": 10.0},
        "formation": {"spacing": 15.0},
        "limits": {"separation": 5.0},
        "uav": [
            {"name": "lead", "start": [30.0, 150.0, 50.0]},
            {"name": "w1", "start": [20.0, 140.0, 50.0]},
            {"name": "w2", "start": [20.0, 160.0, 50.0]},
        ],
        "target": {"position": [270.0, 150.0, 50.0]},
    }
    for key, value in changes.items():
        table, _, name = key.partition("__")
        data[table] = {**data.get(table, {}), name: value} if name else value
    return scenario_from_dict(data)


def rigid_slot_error(pl, scenario) -> np.ndarray:
    """(W, N) m: |p_i - T*_i| to the rigid Eq. 8 slots on the frame along the leader's velocity
    (held below 1 m/s; before that the direction from the leader's start to the target)."""
    s = slots(scenario.formation, pl.p.shape[0] - 1)
    last = np.asarray(scenario.target.position) - pl.p[0, 0]
    out = np.empty((s.shape[0], len(pl.t)))
    for k in range(len(pl.t)):
        if np.linalg.norm(pl.v[0, k]) >= 1.0:
            last = pl.v[0, k]
        psi = math.atan2(last[1], last[0])
        theta = math.atan2(last[2], math.hypot(last[0], last[1]))
        rot = np.zeros((3, 3))
        _rotation(psi, theta, rot)
        slot = pl.p[0, k] + s @ rot.T
        out[:, k] = np.linalg.norm(pl.p[1:, k] - slot, axis=1)
    return out


def test_lengths_scale_with_the_separation_and_the_peak_forces_do_not():
    prm = PlannerParams()
    assert prm.at_scale(Limits()) is prm  # the paper's 20 m: the values as written
    small = prm.at_scale(Limits(separation=5.0))
    assert small.d_safe == pytest.approx(20.0) and small.grid_xy == pytest.approx(12.5)
    assert small.length_scale == 1.0 and small.at_scale(Limits(separation=5.0)) == small
    for name in SCALED:
        if getattr(prm, name) is not None:
            assert getattr(small, name) == pytest.approx(getattr(prm, name) * 0.25 ** SCALED[name])

    def peak(k, l):  # |F| at A = 1/sqrt(2 l): 2 k l A exp(-1/2)
        return 2.0 * k * l / math.sqrt(2.0 * l) * math.exp(-0.5)

    assert peak(small.k_rep, small.l_rep) == pytest.approx(peak(prm.k_rep, prm.l_rep))
    assert peak(small.k_rep_uav, small.l_rep_uav) == pytest.approx(
        peak(prm.k_rep_uav, prm.l_rep_uav)
    )
    assert small.k_att * small.d_att == pytest.approx(prm.k_att * prm.d_att)
    fixed = dataclasses.replace(prm, length_scale=1.0).at_scale(Limits(separation=5.0))
    assert fixed.d_safe == prm.d_safe


def test_tiny_world_plans_reaches_and_holds_its_formation():
    s = tiny()
    pl = plan(s, build_scenario_world(s))
    assert pl.reached
    assert np.linalg.norm(pl.p[0, -1] - np.array(s.target.position)) <= 0.25 + 1e-9
    err = rigid_slot_error(pl, s)
    ok = err <= 0.2  # m, formed: within 0.2 m of the rigid slot for 10 s (scaled 1 m, 10 s)
    hold = round(10.0 / s.planner.dt)
    for i in range(err.shape[0]):
        run = np.convolve(ok[i].astype(int), np.ones(hold, int), mode="valid")
        start = int(np.flatnonzero(run == hold)[0]) + hold
        assert err[i, start:].max() <= 0.02 * s.formation.spacing, i  # 2 % of the spacing


def test_conflicting_small_world_is_refused_naming_the_key():
    with pytest.raises(ScenarioError, match=r"\[formation\] spacing: .*inside the separation"):
        tiny(formation__spacing=4.0)
    low = {"position": [270.0, 150.0, 25.0]}  # 15 m above terrain + clearance
    with pytest.raises(ScenarioError, match=r"\[target\] position: .*repulsion band"):
        tiny(target=low, planner__method="paper")  # the leader would stop short of it
    assert tiny(target=low).target.position[2] == 25.0  # goal_aware's repulsion fades there
    # the same world in the paper's units (length_scale = 1): its target is inside the 80 m band
    with pytest.raises(ScenarioError, match=r"\[target\] position: .*d_safe = 80 m"):
        tiny(planner={"length_scale": 1.0, "method": "paper"})

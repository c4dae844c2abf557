"""The planner on small and adversarial scenarios: the APF dead zone, random obstacles."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from contract.errors import ScenarioError
from harness.setup import load_scenario, scenario_from_dict
from planner import plan
from terrain.scenario_world import build_scenario_world

ROOT = Path(__file__).resolve().parents[1]


def _attracted_straight_at_the_target_is_trapped(s) -> bool:
    """The paper's bare APF (attraction at T, repulsion from zones, drag) stalls in the U."""
    from planner.kernel import _magnitude  # the repulsion's magnitude (Sec. 3.3, capped)

    w = build_scenario_world(s)
    p, v = s.starts[0].copy(), np.zeros(3)
    target = np.array(s.target.position)
    k, l, d_safe = s.planner.k_rep, s.planner.l_rep, s.planner.d_safe
    for _ in range(1200):  # 600 s at 0.5 s
        q = np.zeros(3)
        for z in w.zones:  # the zones only: the terrain is flat
            _, gap, normal = z.nearest(p[None])
            q += _magnitude(float(gap[0]), k, l, d_safe, True) * normal[0]
        e = p - target
        att = -2.0 * s.planner.k_att * e * min(1.0, 80.0 / max(np.linalg.norm(e), 1e-9))
        a = q + att - 0.1 * v
        v = v + 0.5 * a
        p = p + 0.5 * v
    inside_u = 900.0 < p[0] < 1300.0 and 700.0 < p[1] < 1300.0
    return bool(inside_u and np.linalg.norm(v) < 0.1)


def test_trap_is_escaped():
    s = load_scenario(ROOT / "scenarios" / "trap.toml")
    assert _attracted_straight_at_the_target_is_trapped(s)  # the trap is a real dead zone
    s = s.replace(planner=type(s.planner)(**{**s.planner.__dict__, "dt": 0.2}))
    pl = plan(s, build_scenario_world(s))
    assert pl.reached
    w = build_scenario_world(s)
    pts = pl.p.reshape(-1, 3)
    assert w.zone_signed_distance(pts).min() > 0.0
    assert w.height_above_surface(pts).min() >= s.terrain.clearance
    length = np.linalg.norm(np.diff(pl.p[0], axis=0), axis=1).sum()
    straight = np.linalg.norm(np.array(s.target.position) - s.starts[0])
    assert length < 1.25 * straight  # around the U, not a wander


def _random_scenario(draw_zones, peaks, n_wing, start_y, target_y):
    zones = []
    for kind, cx, cy, r in draw_zones:
        z = {"kind": kind, "center": [cx, cy], "radius": r}
        if kind == "weather":
            z["z"] = [0.0, 600.0]
        zones.append(z)
    data = {
        "name": "random",
        "world": {"x": [0.0, 2000.0], "y": [0.0, 1500.0], "z": [0.0, 600.0]},
        "terrain": {
            "kind": "peaks" if peaks else "flat",
            "resolution": 25.0,
            "clearance": 30.0,
            **(
                {"peaks": [{"x": px, "y": py, "height": h, "sigma": sg} for px, py, h, sg in peaks]}
                if peaks
                else {}
            ),
        },
        "zones": zones,
        "formation": {"spacing": 60.0},
        "uav": [{"name": "lead", "start": [100.0, start_y, 350.0]}]
        + [
            {"name": f"w{i}", "start": [60.0 - 20 * i, start_y + (-1) ** i * 40.0 * i, 350.0]}
            for i in range(1, n_wing + 1)
        ],
        "target": {"position": [1900.0, target_y, 350.0]},
        "planner": {"dt": 0.25, "t_max": 1500.0},
    }
    return scenario_from_dict(data)


zone_st = st.tuples(
    st.sampled_from(["radar", "weather"]),
    st.floats(600.0, 1400.0),
    st.floats(300.0, 1200.0),
    st.floats(80.0, 220.0),
)
peak_st = st.tuples(
    st.floats(300.0, 1700.0),
    st.floats(200.0, 1300.0),
    st.floats(50.0, 250.0),
    st.floats(100.0, 300.0),
)


@settings(
    max_examples=10,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(
    st.lists(zone_st, min_size=1, max_size=3),
    st.lists(peak_st, max_size=2),
    st.integers(0, 2),
    st.floats(400.0, 1100.0),
    st.floats(400.0, 1100.0),
)
def test_random_small_scenarios_never_enter_a_zone(zones, peaks, n_wing, start_y, target_y):
    try:
        s = _random_scenario(zones, peaks, n_wing, start_y, target_y)
    except ScenarioError:
        assume(False)  # a start or the target inside a zone or under the clearance
        return
    pl = plan(s, build_scenario_world(s))
    assert pl.reached
    w = build_scenario_world(s)
    pts = pl.p.reshape(-1, 3)
    assert np.all(np.isfinite(pts))
    assert w.zone_signed_distance(pts).min() > 0.0
    assert w.height_above_surface(pts).min() >= s.terrain.clearance * (1 - 1e-9)


@pytest.mark.parametrize("n_wing", [0, 1])
def test_tiny_formations_plan(n_wing):
    s = _random_scenario([], [], n_wing, 750.0, 750.0)
    pl = plan(s, build_scenario_world(s))
    assert pl.reached and pl.p.shape[0] == 1 + n_wing
    assert pl.formed_time[0] == 0.0

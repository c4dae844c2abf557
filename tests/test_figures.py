"""harness.figures: the series drawn are the stated errors, and the PNGs are written whole."""

from __future__ import annotations

from types import SimpleNamespace

import matplotlib.image as mpimg
import numpy as np
import pytest
from test_render_synthetic import (
    INFLUENCE,
    TRACK_ERR,
    formation_magnitude,
    make_flight,
    make_plan,
    make_scenario,
)

from harness.figures import (
    DPI,
    PALETTE,
    bound_limit,
    draw_figures,
    flying_state_series,
    formation_error_series,
    tracking_error_series,
    uav_color,
)

METRICS = {
    "tracking_error_max": 0.3,
    "bounds": [
        {"name": "tracking_error_max", "value": 0.3, "limit": 1.5, "pass": True},
        {"name": "formation_error_max", "value": 2.9, "limit": 2.5, "pass": False},
    ],
}


@pytest.fixture(scope="module")
def run():
    scenario = make_scenario()
    plan = make_plan(scenario)
    return scenario, plan, make_flight(plan)


def test_formation_series_is_the_distance_to_the_virtual_target(run):
    _, plan, _ = run
    s = formation_error_series(plan)
    assert s.names == ("wingman1", "wingman2", "wingman3", "wingman4")
    np.testing.assert_array_equal(s.error, np.linalg.norm(plan.p - plan.target, axis=-1)[1:])
    for w in range(4):  # the closed form the synthetic plan was built from
        np.testing.assert_allclose(s.error[w], formation_magnitude(plan.t, w + 1), rtol=1e-12)
        np.testing.assert_array_equal(s.before_formed[w], plan.t < plan.formed_time[w + 1])
    i, t0, t1 = INFLUENCE
    np.testing.assert_array_equal(s.influence[i - 1], (plan.t >= t0) & (plan.t < t1))
    np.testing.assert_array_equal(s.scored, ~s.before_formed & ~s.influence)


def test_formation_series_of_a_wingman_that_never_formed(run):
    _, plan, _ = run
    never = SimpleNamespace(
        **{**vars(plan), "formed_time": np.array([np.nan, np.nan, 50.0, 50.0, 50.0])}
    )
    s = formation_error_series(never)
    assert s.before_formed[0].all()  # shaded all along ...
    np.testing.assert_array_equal(
        s.scored[0], ~s.influence[0]
    )  # ... and scored from its start (metrics)


def test_formation_series_without_masks_and_bad_shapes(run):
    _, plan, _ = run
    bare = {"t": plan.t, "p": plan.p, "target": plan.target}
    s = formation_error_series(bare)
    assert s.scored.all() and not s.influence.any()
    with pytest.raises(ValueError, match=r"plan.p .* must be \(U, N="):
        formation_error_series({"t": plan.t, "p": plan.p[:, :-1], "target": plan.target[:, :-1]})


def test_tracking_series_and_crash(run):
    _, _, flight = run
    t, err = tracking_error_series(flight)
    np.testing.assert_allclose(err, TRACK_ERR, atol=1e-9)  # rounding of km-scale coordinates
    crashed = SimpleNamespace(
        **{**vars(flight), "crash_time": np.array([np.nan, 100.0, np.nan, np.nan, np.nan])}
    )
    _, err = tracking_error_series(crashed)
    assert np.isnan(err[1, t > 100.0]).all() and np.isfinite(err[1, t <= 100.0]).all()
    assert np.isfinite(err[[0, 2, 3, 4]]).all()


def test_flying_state_of_the_straight_leader(run):
    _, plan, flight = run
    s = flying_state_series(plan)
    np.testing.assert_allclose(s["vh"][0], 10.0, rtol=1e-9)
    np.testing.assert_allclose(s["vz"][0], 0.5, rtol=1e-9)
    np.testing.assert_allclose(s["ah"][0], 0.0, atol=1e-9)
    f = flying_state_series(flight)  # no `a` in a flight: d/dt of its logged velocity
    np.testing.assert_allclose(f["az"], np.gradient(flight.v[..., 2], flight.t, axis=1))


def test_bound_limit_prefers_metrics_then_fallback():
    assert bound_limit(METRICS, "formation_error_max", 9.0) == 2.5
    assert bound_limit(METRICS, "min_separation", 20.0) == 20.0
    assert bound_limit(None, "tracking_error_max") is None


def test_uav_colours_are_the_palette():
    assert uav_color(0) == pytest.approx((0x1F / 255, 0x77 / 255, 0xB4 / 255))
    assert uav_color(len(PALETTE) + 3) == uav_color(3)


def test_draw_figures_writes_whole_readable_pngs(run, tmp_path):
    scenario, plan, flight = run
    out = tmp_path / "figures"
    paths = draw_figures(scenario, plan, flight, METRICS, out)
    names = [p.name for p in paths]
    assert names == [
        "formation_error.png",
        "tracking_error.png",
        "flying_state.png",
        "paths_topdown.png",
        "paths_3d.png",
    ]
    sizes = {"tracking_error.png": (7, 10), "flying_state.png": (7.5, 12), "paths_3d.png": (8, 10)}
    for p in paths:
        img = mpimg.imread(p)
        assert p.stat().st_size > 10_000
        if p.name in sizes:
            h, w = sizes[p.name]
            assert img.shape == (round(h * DPI), round(w * DPI), 4)
        assert img[..., :3].std() > 0.05  # something is drawn
    assert sorted(f.name for f in out.iterdir()) == sorted(names)  # no temporary file left


def test_draw_figures_of_a_plan_alone(run, tmp_path):
    scenario, plan, _ = run
    paths = draw_figures(scenario, plan, None, {}, tmp_path)
    assert "tracking_error.png" not in [p.name for p in paths] and len(paths) == 4


def test_a_lone_leader_draws_every_figure(tmp_path):
    scenario = make_scenario(n_uav=1)
    plan = make_plan(scenario)
    paths = draw_figures(scenario, plan, make_flight(plan), {}, tmp_path)
    assert len(paths) == 5 and all(p.stat().st_size > 10_000 for p in paths)
    assert formation_error_series(plan).error.shape == (0, len(plan.t))

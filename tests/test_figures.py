"""harness.figures: the series drawn are the stated errors, and the PNGs are written whole."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import matplotlib.image as mpimg
import numpy as np
import pytest
from test_render_synthetic import (
    TRACK_ERR,
    formation_magnitude,
    make_checked_setup,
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
from harness.setup import load_setup
from scoring import Verdict, compute_metrics

BOUNDS = (
    Verdict("tracking_error_max", 0.3, 1.5, True, "bound"),
    Verdict("formation_error_max", 2.9, 2.5, False, "bound"),
)


def rigid_case():
    """test_rigid's two-UAV run (the wingman 12 m behind after 250 s, a weather cell beside
    its path): the setup, the plan, the flight and the scores."""
    from test_rigid import behind
    from test_rigid import run as rigid_run
    from test_rigid import scenario as rigid_scenario

    cell = {"kind": "weather", "center": [1500.0, 60.0], "radius": 30.0, "z": [0.0, 1000.0]}
    setup = load_setup(rigid_scenario(zones=[cell]), airframe=False)
    plan, flight = rigid_run(behind(12.0, after=250.0))
    return setup, plan, flight, compute_metrics(setup.scenario, setup.world, plan, flight)


@pytest.fixture(scope="module")
def scores():
    """Real scores whose bounds table is ``BOUNDS``."""
    return dataclasses.replace(rigid_case()[3], bounds=BOUNDS)


@pytest.fixture(scope="module")
def run():
    setup = make_checked_setup()
    plan = make_plan(make_scenario())
    return setup, plan, make_flight(plan)


def test_formation_series_without_a_scenario_is_the_planners_steering_error(run):
    _, plan, _ = run
    s = formation_error_series(plan)  # no Scenario: no slots to rebuild, so it says what it is
    assert not s.rigid and s.names == ("wingman1", "wingman2", "wingman3", "wingman4")
    np.testing.assert_array_equal(s.error, np.linalg.norm(plan.p - plan.target, axis=-1)[1:])
    for w in range(4):  # the closed form the synthetic plan was built from
        np.testing.assert_allclose(s.error[w], formation_magnitude(plan.t, w + 1), rtol=1e-12)
    assert s.scored.all() and not s.any_excused.any()  # the planner's flags are not read
    with pytest.raises(ValueError, match=r"plan.p .* must be \(U, N="):
        formation_error_series({"t": plan.t, "p": plan.p[:, :-1], "target": plan.target[:, :-1]})
    with pytest.raises(ValueError, match="needs its scenario"):
        formation_error_series({"t": plan.t, "p": plan.p})


def test_formation_series_with_a_scenario_is_what_the_metrics_score():
    setup, plan, _, scores = rigid_case()
    s = formation_error_series(plan, setup)
    m = scores.to_json()
    assert s.rigid
    assert np.nanmax(np.where(s.scored[0], s.error[0], np.nan)) == m["formation_error_max"]
    assert m["formation_error_max"] == pytest.approx(12.0)
    np.testing.assert_allclose(s.steering, 0.0)  # plan.target is the wingman itself here
    zone = s.excused["zone"][0]
    assert plan.t[zone].min() == 140.0 and plan.t[zone].max() == 160.0
    assert not s.excused["terrain"].any() and not s.excused["uav"].any()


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


def test_bound_limit_prefers_the_scores_then_fallback(scores):
    assert bound_limit(scores, "formation_error_max", 9.0) == 2.5
    assert bound_limit(scores, "min_separation", 20.0) == 20.0
    assert bound_limit(None, "tracking_error_max") is None


def test_uav_colours_are_the_palette():
    assert uav_color(0) == pytest.approx((0x1F / 255, 0x77 / 255, 0xB4 / 255))
    assert uav_color(len(PALETTE) + 3) == uav_color(3)


@pytest.mark.parametrize("as_json", [False, True], ids=["Scores", "metrics.json"])
def test_draw_figures_writes_whole_readable_pngs(run, scores, as_json, tmp_path):
    setup, plan, flight = run
    out = tmp_path / "figures"
    paths = draw_figures(setup, plan, flight, scores.to_json() if as_json else scores, out)
    names = [p.name for p in paths]
    assert names == [
        "formation_error.png",
        "formation_shape.png",
        "tracking_error.png",
        "flying_state.png",
        "paths_topdown.png",
        "paths_3d.png",
    ]
    sizes = {"tracking_error.png": (7, 11), "flying_state.png": (7.5, 13), "paths_3d.png": (8, 11)}
    for p in paths:
        img = mpimg.imread(p)
        assert p.stat().st_size > 10_000
        if p.name in sizes:
            h, w = sizes[p.name]
            assert img.shape == (round(h * DPI), round(w * DPI), 4)
        assert img[..., :3].std() > 0.05  # something is drawn
    assert sorted(f.name for f in out.iterdir()) == sorted(names)  # no temporary file left


def test_draw_figures_of_a_plan_alone(run, tmp_path):
    setup, plan, _ = run
    paths = draw_figures(setup, plan, None, None, tmp_path)  # bound lines from [bounds]
    assert "tracking_error.png" not in [p.name for p in paths] and len(paths) == 5


def test_a_lone_leader_draws_every_figure(tmp_path):
    setup = make_checked_setup(n_uav=1)
    plan = make_plan(make_scenario(n_uav=1))
    paths = draw_figures(setup, plan, make_flight(plan), None, tmp_path)
    assert "formation_shape.png" not in [p.name for p in paths]  # no wingman, no shape
    assert len(paths) == 5 and all(p.stat().st_size > 10_000 for p in paths)
    assert formation_error_series(plan).error.shape == (0, len(plan.t))
    assert formation_error_series(plan, setup).error.shape == (0, len(plan.t))

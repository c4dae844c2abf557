"""What a user's own pytest file looks like (docs/python.md shows this one): the ``uavform_run``
fixture of the installed pytest plugin runs a scenario once per session and caches it; the
assertion helpers name the failing bound."""

from __future__ import annotations

from pathlib import Path

import pytest

from harness.pytest_helpers import assert_bounds, assert_metric
from scoring import Scores

SMALL = Path(__file__).resolve().parents[1] / "scenarios" / "small.toml"


def test_tracking_error_within_the_bound(uavform_run):
    result = uavform_run(SMALL)
    assert_bounds(result, only=("tracking_error_max", "crashes"))
    assert result.metrics["tracking_error_max"] < 0.5


def test_the_formation_keeps_its_shape_and_each_wingman_flies_its_plan(uavform_run):
    result = uavform_run(SMALL)  # the same run as above: cached for the session
    assert_metric(result, "formation_shape_error_max", below=1.0)
    for name in result.scenario.names[1:]:
        planned = assert_metric(result, "formation_error_max", above=0.0, uav=name)
        flown = assert_metric(result, "flown_formation_error_max", above=0.0, uav=name)
        assert abs(flown - planned) < 0.5  # the flight adds at most its tracking error


def test_the_run_is_cached_and_failures_name_the_bound(uavform_run):
    first = uavform_run(SMALL)
    assert uavform_run(SMALL) is first
    with pytest.raises(AssertionError, match=r"tracking_error_max\[lead\] = .* is not below 1e-09"):
        assert_metric(first, "tracking_error_max", below=1e-9, uav="lead")
    with pytest.raises(AssertionError, match="no such bound"):
        assert_bounds(first, only=("no_such_bound",))


def test_the_helpers_take_a_result_its_scores_or_its_metrics_json(uavform_run):
    result = uavform_run(SMALL)
    scores = Scores.from_json(result.metrics)
    for given in (result, scores, result.metrics):
        assert_bounds(given, only=("tracking_error_max", "crashes"))
        got = assert_metric(given, "tracking_error_max", below=0.5, uav="lead")
        assert got == scores.uav("lead").tracking.tracking_error_max

"""scoring's typed results: ``metrics.json`` read into ``Scores`` and written back unchanged, one
type for the planned and the flown formation, bounds rows that round-trip, and a stage that
imports no mujoco and no matplotlib."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from io_runs import ROOT, small_run

from harness.run_folder import RunFolder
from scoring import (
    FormationScore,
    Scores,
    Verdict,
    WingmanFormation,
    as_scores,
    compute_metrics,
)
from scoring.results import FLOWN, FORMATION_PLANNED


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """The small run's files read back (``RunFolder.read``), metrics.json as written."""
    return RunFolder(small_run(tmp_path_factory)).read()


def test_metrics_json_reads_into_scores_and_back_unchanged(files):
    m = files.metrics
    scores = Scores.from_json(m)
    assert scores.to_json() == m
    assert json.dumps(scores.to_json(), indent=2) == json.dumps(m, indent=2)  # the key order too
    assert as_scores(m) == scores and as_scores(scores) is scores


def test_the_scores_recomputed_from_the_files_are_the_ones_written(files):
    setup = files.setup
    got = compute_metrics(setup.scenario, setup.world, files.plan, files.flight)
    assert json.loads(json.dumps(got.to_json())) == files.metrics
    assert got == Scores.from_json(files.metrics)  # the same types, read back or computed


def test_the_planned_and_the_flown_formation_are_one_type(files):
    scores = Scores.from_json(files.metrics)
    assert type(scores.planned) is type(scores.flown) is FormationScore
    planned = scores.planned.to_json(FORMATION_PLANNED)
    assert set(scores.flown.to_json(FLOWN)) == {FLOWN + key for key in planned}
    leader, *wingmen = scores.per_uav
    assert leader.planned is None and leader.flown is None
    assert wingmen and all(type(u.planned) is type(u.flown) is WingmanFormation for u in wingmen)
    names = files.scenario.names
    assert [u.name for u in scores.per_uav] == list(names)
    assert scores.uav(names[1]) is wingmen[0]


def test_the_bounds_rows_round_trip_and_read_as_the_table_does(files):
    scores = Scores.from_json(files.metrics)
    assert scores.bounds and [v.to_json() for v in scores.bounds] == files.metrics["bounds"]
    for row in scores.bounds:
        assert Verdict.from_json(row.to_json()) == row
        assert scores.bound(row.name) is next(v for v in scores.bounds if v.name == row.name)
        assert row.verdict == (
            "pass" if row.passed else "FAIL" + (f": {row.why}" if row.why else "")
        )
    assert scores.passed == all(r["pass"] for r in files.metrics["bounds"])
    assert scores.failed == tuple(v for v in scores.bounds if not v.passed)
    assert scores.bound("no_such_metric") is None
    failed = Verdict(
        "tracking_error_max", 0.61234, 0.5, False, "bound", "0.6123 is above the limit 0.5"
    )
    assert failed.to_json()["pass"] is False and failed.to_json()["why"] == failed.why
    assert Verdict.from_json(json.loads(json.dumps(failed.to_json()))) == failed
    assert failed.shown() == ("0.6123", "0.5") and failed.verdict == f"FAIL: {failed.why}"


def test_scoring_imports_no_mujoco_no_matplotlib_no_flight_no_planner():
    """In a fresh interpreter: ``scoring`` and every module of it, and nothing heavy with them."""
    code = (
        "import importlib, pkgutil, sys\n"
        "import scoring\n"
        "mods = [m.name for m in pkgutil.iter_modules(scoring.__path__)]\n"
        "for m in mods:\n"
        "    importlib.import_module('scoring.' + m)\n"
        "top = {k.split('.')[0] for k in sys.modules}\n"
        "print(len(mods), sorted(top & {'mujoco', 'matplotlib', 'flight', 'planner', 'harness'}))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.split(maxsplit=1)
    assert int(out[0]) >= 8, out  # bounds, flyability, formation, limits, metrics, results, ...
    assert out[1].strip() == "[]", f"scoring pulled in {out[1].strip()}"

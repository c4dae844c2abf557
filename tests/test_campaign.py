"""Campaigns with a fake run function: seeding, statuses, timeouts, resume, whole rows, backends.

The fake run is a pure function of the run's scenario (its seed and disturbances), so every
test here checks the campaign's machinery exactly, in seconds, without the planner or MuJoCo.
"""

from __future__ import annotations

import csv
import json
import signal
import sys
import time
from pathlib import Path

import pytest

from contract.flight import CampaignParams, Disturbances
from contract.scenario import UAV, Scenario, Target
from contract.setup import Setup
from contract.world import WorldBox
from harness.campaign import backends
from harness.campaign import runner as campaign
from harness.campaign.runner import CampaignError, draw_disturbances, run_campaign, run_scenario

SEED = 40
RAISES, SLEEPS, CRASHES, FAILS = SEED + 2, SEED + 3, SEED + 4, SEED + 5
TIMEOUT = 1.0  # s, the fake sleeper's limit; it would sleep 60 s


def fake_scenario(**campaign_fields) -> Setup:
    """A setup built directly (no terrain is built: the fake run never looks at the world)."""
    fields = dict(
        wind_speed=(0.0, 8.0), gust_sigma=(0.5, 1.5), mass_error=(-0.05, 0.05), timeout=TIMEOUT
    )
    fields.update(campaign_fields)
    s = Scenario(
        name="fake",
        world=WorldBox(x=(0.0, 1000.0), y=(0.0, 1000.0), z=(0.0, 500.0)),
        uav=(UAV("lead", (100.0, 100.0, 200.0)), UAV("w1", (150.0, 100.0, 200.0))),
        target=Target((900.0, 900.0, 300.0)),
        seed=SEED,
        disturbances=Disturbances(noise_position=0.03),
        campaign=CampaignParams(**fields),
    )
    return Setup(scenario=s, world="no world")


def fake_plan(setup):
    assert setup.world == "no world"  # the base setup's world, not rebuilt
    return {"planned_for": setup.scenario.name}


def fake_run(setup, plan) -> dict:
    """Metrics from the seed and the disturbances only; special seeds raise, sleep, crash, fail."""
    scenario = setup.scenario
    assert setup.world == "no world"  # every run flies over the base setup's world
    d = scenario.disturbances
    assert plan == {"planned_for": "fake"}
    if scenario.seed == RAISES:
        raise RuntimeError("fake failure\nsecond line")
    if scenario.seed == SLEEPS:
        time.sleep(60.0)
    wind = (d.wind[0] ** 2 + d.wind[1] ** 2) ** 0.5
    track = 0.1 + 0.05 * wind + d.mass_error + d.gust_sigma / 7.0
    return {
        "tracking_error_max": track,
        "tracking_error_rms": track / 3.0,
        "formation_error_max": 0.25,
        "flown_formation_error_max": 0.3 + d.noise_position,
        "min_separation": 80.0,
        "min_clearance": 150.0,
        "zone_penetration_max": 0.0,
        "leader_arrival_error": 1.0 / 3.0,
        "mission_time": 123.4,
        "path_length": {"lead": 1000.0 + scenario.seed, "w1": 1001.5},
        "crashes": 1 if scenario.seed == CRASHES else 0,
        "bounds": [{"name": "tracking_error_max", "pass": scenario.seed != FAILS}],
    }


def stuck_run(setup, plan) -> dict:
    """Index 1 ignores SIGALRM (like a run inside one long C call): only the parent can stop it."""
    if setup.scenario.seed == SEED + 1:
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGALRM})
        time.sleep(60.0)
    return fake_run(setup, plan)


def read(out: Path) -> list[dict[str, str]]:
    with open(out / "runs.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def without_wall(rows):
    return [{k: v for k, v in row.items() if k != "wall_s"} for row in rows]


def test_draws_depend_on_the_run_seed_only():
    s = fake_scenario().scenario
    a, b = draw_disturbances(s, 3), draw_disturbances(s, 3)
    assert a == b
    assert draw_disturbances(s, 4) != a
    speed = (a.wind[0] ** 2 + a.wind[1] ** 2) ** 0.5
    assert 0.0 <= speed <= 8.0 and a.wind[2] == 0.0
    assert 0.5 <= a.gust_sigma <= 1.5 and -0.05 <= a.mass_error <= 0.05
    assert a.noise_position == 0.03  # not in [campaign]: the [disturbances] value is kept
    assert a.thrust_error == 0.0
    # Naming one more range leaves the other draws as they were (one stream per value).
    more = draw_disturbances(fake_scenario(thrust_error=(-0.1, 0.1)).scenario, 3)
    assert more.wind == a.wind and more.mass_error == a.mass_error and more.thrust_error != 0.0
    fixed = draw_disturbances(
        fake_scenario(wind_speed=(5.0, 5.0), wind_direction=(90.0, 90.0)).scenario, 0
    )
    assert fixed.wind[1] == 5.0 and abs(fixed.wind[0]) < 1e-12
    run = run_scenario(s, 3)
    assert run.seed == SEED + 3 and run.disturbances == a
    kept = campaign.run_setup(fake_scenario(), 3)
    assert kept.scenario == run and kept.world == "no world"  # the base world, not rebuilt


def test_statuses_timeout_and_error_are_recorded(tmp_path):
    """6 runs on 2 processes: one raises, one sleeps past the timeout, one crashes, one fails."""
    t0 = time.perf_counter()
    summary = run_campaign(
        fake_scenario(), runs=6, out=tmp_path / "c", workers=2, _run_fn=fake_run, _plan_fn=fake_plan
    )
    elapsed = time.perf_counter() - t0
    rows = read(tmp_path / "c")
    assert [int(r["index"]) for r in rows] == list(range(6))
    assert [int(r["seed"]) for r in rows] == [SEED + i for i in range(6)]
    status = [r["status"] for r in rows]
    assert status == ["ok", "ok", "error", "timeout", "crashed", "bound_failed"]
    assert rows[2]["error"] == "RuntimeError: fake failure"  # one line
    assert "timeout of 1 s" in rows[3]["error"]
    assert rows[5]["failed_bounds"] == "tracking_error_max"
    assert rows[2]["tracking_error_max"] == "" and float(rows[0]["tracking_error_max"]) > 0.1
    assert rows[0]["path_length_lead"] == str(1000.0 + SEED)
    assert float(rows[3]["wall_s"]) < 10.0  # abandoned at the timeout, not after 60 s
    assert elapsed < 45.0
    assert summary["runs"] == 6 and summary["ok"] == 2
    assert summary["success_rate"] == pytest.approx(2 / 6)
    assert summary["status_counts"] == {
        "ok": 2,
        "bound_failed": 1,
        "crashed": 1,
        "error": 1,
        "timeout": 1,
    }
    q = summary["quantiles"]["tracking_error_max"]
    assert list(q) == ["0", "0.05", "0.25", "0.5", "0.75", "0.95", "1"]
    assert q["0"] <= q["0.5"] <= q["1"]
    assert json.loads((tmp_path / "c" / "summary.json").read_text()) == summary
    for name in ("error_distribution.png", "error_vs_wind.png"):
        assert (tmp_path / "c" / "figures" / name).stat().st_size > 10_000
    assert json.loads((tmp_path / "c" / "scenario.json").read_text())["seed"] == SEED


def test_plans_once_for_all_runs(tmp_path):
    calls = []

    def counting_plan(setup):
        calls.append(setup.scenario.seed)
        return fake_plan(setup)

    run_campaign(
        fake_scenario(),
        runs=3,
        out=tmp_path / "c",
        workers=1,
        _run_fn=fake_run,
        _plan_fn=counting_plan,
    )
    assert len(calls) == 1


def test_a_failed_plan_makes_its_runs_errors(tmp_path):
    def failing_plan(scenario):
        raise ValueError("no way through")

    summary = run_campaign(
        fake_scenario(), runs=2, out=tmp_path / "c", _run_fn=fake_run, _plan_fn=failing_plan
    )
    rows = read(tmp_path / "c")
    assert [r["status"] for r in rows] == ["error", "error"]
    assert rows[0]["error"] == "planning failed: ValueError: no way through"
    assert summary["ok"] == 0


def test_a_run_deaf_to_its_timeout_is_abandoned(tmp_path, monkeypatch):
    """The parent's deadline (timeout + grace) restarts the pool; the other runs still finish."""
    monkeypatch.setattr(backends, "HARD_GRACE", 6.0)  # > a loaded pool start-up
    run_campaign(
        fake_scenario(),
        runs=4,
        out=tmp_path / "c",
        workers=2,
        _run_fn=stuck_run,
        _plan_fn=fake_plan,
    )
    rows = read(tmp_path / "c")
    assert [r["status"] for r in rows] == ["ok", "timeout", "error", "timeout"]
    assert "abandoned" in rows[1]["error"]
    reference = tmp_path / "ref"
    run_campaign(
        fake_scenario(), runs=4, out=reference, workers=1, _run_fn=fake_run, _plan_fn=fake_plan
    )
    assert without_wall(rows)[0] == without_wall(read(reference))[0]


def test_same_rows_for_any_number_of_workers(tmp_path):
    scenario = fake_scenario()
    one = run_campaign(
        scenario, runs=3, out=tmp_path / "a", workers=1, _run_fn=fake_run, _plan_fn=fake_plan
    )
    two = run_campaign(
        scenario, runs=3, out=tmp_path / "b", workers=2, _run_fn=fake_run, _plan_fn=fake_plan
    )
    assert without_wall(read(tmp_path / "a")) == without_wall(read(tmp_path / "b"))
    assert one["workers"] == 1 and two["workers"] == 2


def test_resume_runs_only_the_missing_indices(tmp_path):
    out = tmp_path / "c"
    s = fake_scenario()
    run_campaign(s, runs=2, out=out, _run_fn=fake_run, _plan_fn=fake_plan)
    first = read(out)
    with pytest.raises(CampaignError, match="already holds"):
        run_campaign(s, runs=4, out=out, _run_fn=fake_run, _plan_fn=fake_plan)
    summary = run_campaign(s, runs=4, out=out, resume=True, _run_fn=fake_run, _plan_fn=fake_plan)
    rows = read(out)
    assert summary["runs"] == 4 and summary["runs_this_call"] == 2
    assert rows[:2] == first  # kept verbatim, wall_s included
    assert [r["index"] for r in rows] == ["0", "1", "2", "3"]
    again = run_campaign(s, runs=4, out=out, resume=True, _run_fn=fake_run, _plan_fn=fake_plan)
    assert again["runs_this_call"] == 0 and read(out) == rows
    other = s.with_scenario(s.scenario.replace(seed=SEED + 100))
    with pytest.raises(CampaignError, match="another scenario"):
        run_campaign(other, runs=4, out=out, resume=True, _run_fn=fake_run, _plan_fn=fake_plan)
    with pytest.raises(CampaignError, match="--resume needs"):
        run_campaign(s, runs=4, resume=True, _run_fn=fake_run, _plan_fn=fake_plan)


def test_an_interruption_leaves_only_whole_rows(tmp_path):
    out = tmp_path / "c"
    seen = []

    def interrupt_after_two(stage, fraction):
        if stage == "runs":
            seen.append(fraction)
            if len(seen) == 2:
                raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_campaign(
            fake_scenario(),
            runs=6,
            out=out,
            workers=1,
            _run_fn=fake_run,
            _plan_fn=fake_plan,
            progress=interrupt_after_two,
        )
    rows = read(out)
    assert [r["index"] for r in rows] == ["0", "1"]
    assert all(None not in r.values() and r["status"] == "ok" for r in rows)
    assert sorted(p.name for p in out.iterdir()) == ["runs.csv", "scenario.json"]  # no .part
    summary = run_campaign(
        fake_scenario(), runs=6, out=out, resume=True, _run_fn=fake_run, _plan_fn=fake_plan
    )
    assert summary["runs_this_call"] == 4 and summary["ok"] == 2


def test_bad_arguments_are_refused(tmp_path, monkeypatch):
    s = fake_scenario()
    with pytest.raises(CampaignError, match="--runs"):
        run_campaign(s, runs=0, out=tmp_path / "a")
    with pytest.raises(CampaignError, match="--backend"):
        run_campaign(s, runs=1, backend="slurm", out=tmp_path / "a")
    with pytest.raises(CampaignError, match="--workers"):
        run_campaign(s, runs=1, workers=0, out=tmp_path / "a")
    monkeypatch.setattr(campaign, "import_ray", lambda: None)
    with pytest.raises(CampaignError, match=r"pip install 'uavform\[ray\]'"):
        run_campaign(s, runs=1, backend="ray", out=tmp_path / "a")
    assert not (tmp_path / "a").exists()


@pytest.mark.ray
def test_ray_gives_the_same_rows_as_the_pool(tmp_path):
    pytest.importorskip("ray", reason="the ray extra is not installed (pip install 'uavform[ray]')")
    from ray import cloudpickle

    # The fake run lives in this test module, which Ray's workers cannot import by name.
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    try:
        ray_summary = run_campaign(
            fake_scenario(),
            runs=6,
            backend="ray",
            workers=2,
            out=tmp_path / "ray",
            _run_fn=fake_run,
            _plan_fn=fake_plan,
        )
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    run_campaign(
        fake_scenario(),
        runs=6,
        out=tmp_path / "local",
        workers=2,
        _run_fn=fake_run,
        _plan_fn=fake_plan,
    )
    assert without_wall(read(tmp_path / "ray")) == without_wall(read(tmp_path / "local"))
    assert ray_summary["backend"] == "ray" and ray_summary["workers"] == 2

"""``uavform suite``: missions x planners flown and scored into one leaderboard; resumed after a
kill with the same rows; the same rows on the local and the Ray backends; bad input refused
before anything is written; the leaderboard's statistics from its rows alone."""

from __future__ import annotations

import csv
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from harness.cli import main
from harness.suite import leaderboard as lb
from harness.suite.cells import CELL, CellKey, cell_folder

ROOT = Path(__file__).resolve().parents[1]
SMALL = ROOT / "scenarios" / "small.toml"
# A fast planner for the suite's own tests: every UAV straight to the target, and one that fails.
PLANNERS = textwrap.dedent(
    """
    import numpy as np

    from planner.plugins import make_plan


    def plan(scenario, world):
        start = scenario.starts
        goal = np.asarray(scenario.target.position)
        duration = np.linalg.norm(goal - start[0]) / (0.5 * scenario.limits.v_horizontal)
        t = np.arange(0.0, duration + 10.0, scenario.planner.dt)
        s = np.clip(t / duration, 0.0, 1.0)[None, :, None]
        p = start[:, None, :] + s * s * (3.0 - 2.0 * s) * (goal - start[0])
        return make_plan(scenario, t, np.clip(p, scenario.world.lo, scenario.world.hi))


    def broken(scenario, world):
        raise RuntimeError("no way through")
    """
)


@pytest.fixture(scope="module")
def planners(tmp_path_factory):
    path = tmp_path_factory.mktemp("suite_plugins") / "fast.py"
    path.write_text(PLANNERS)
    return path


def _rows(folder: Path) -> list[dict[str, str]]:
    """The leaderboard's rows without their timing columns (the costs vary run to run)."""
    with open(folder / lb.CSV, newline="") as fh:
        return [{k: v for k, v in r.items() if k not in lb.TIMING_COLUMNS}
                for r in csv.DictReader(fh)]  # fmt: skip


def _argv(planners: Path, out: Path, *extra: str) -> list[str]:
    return ["-q", "suite", "gen:open:1", str(SMALL), "--planner", "uavform", "--planner",
            f"{planners}:plan", "--no-figures", "--out", str(out), *extra]  # fmt: skip


def test_a_suite_killed_halfway_finishes_with_the_same_rows(planners, tmp_path):
    whole = tmp_path / "whole"
    assert main(_argv(planners, whole)) in (0, 1)
    rows = _rows(whole)
    assert len(rows) == 4  # 2 missions x 2 planners
    assert {r["planner"] for r in rows} == {"uavform", f"{planners}:plan"}
    assert {r["kind"] for r in rows} == {"open", "scenario"}
    assert all(r["outcome"] in lb.OUTCOMES and r["mission_time"] for r in rows)
    killed = tmp_path / "killed"
    cmd = [sys.executable, "-m", "harness.cli", *_argv(planners, killed), "--workers", "1"]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)  # fmt: skip
    deadline = time.monotonic() + 240
    while not list(killed.glob(f"cells/*/{CELL}")) and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the suite and its workers, mid-way
    proc.wait()
    done = list(killed.glob(f"cells/*/{CELL}"))
    assert 1 <= len(done) < 4, "the kill came before the first cell or after the last"
    first = {p.parent.name: p.stat().st_mtime_ns for p in done}
    assert main(_argv(planners, killed)) in (0, 1)
    assert _rows(killed) == rows  # the same rows, in the same order
    for name, mtime in first.items():  # no cell run twice: the done ones were not touched
        assert (killed / "cells" / name / CELL).stat().st_mtime_ns == mtime


@pytest.mark.ray
def test_the_local_and_the_ray_backends_give_the_same_rows(planners, tmp_path):
    pytest.importorskip("ray")
    argv = ["-q", "suite", str(SMALL), "--planner", f"{planners}:plan", "--planner", "uavform",
            "--no-figures", "--workers", "2"]  # fmt: skip
    assert main([*argv, "--out", str(tmp_path / "local")]) in (0, 1)
    assert main([*argv, "--backend", "ray", "--out", str(tmp_path / "ray")]) in (0, 1)
    assert _rows(tmp_path / "local") == _rows(tmp_path / "ray")
    assert len(_rows(tmp_path / "ray")) == 2


def test_outputs_and_a_failing_planner_recorded_as_its_cells_error(planners, tmp_path, capsys):
    out = tmp_path / "s"
    code = main(["suite", str(SMALL), "--planner", f"{planners}:broken", "--planner", "uavform",
                 "--out", str(out)])  # fmt: skip
    assert code == 1  # a cell failed: exit 1, the rows written
    rows = {r["planner"]: r for r in _rows(out)}
    bad = rows[f"{planners}:broken"]
    assert bad["outcome"] == "error" and "no way through" in bad["error"]
    assert bad["mission_time"] == ""  # nothing flew: no metric stands in
    assert rows["uavform"]["outcome"] == "ok"
    for name in (lb.CSV, lb.MD, lb.PNG):
        assert (out / name).stat().st_size > 0
    text = (out / lb.MD).read_text()
    assert "| `uavform` | 1/1 (100.0 %)" in text and f"| `{planners}:broken` | 0/1 (0.0 %)" in text
    worst = cell_folder(out, CellKey("small", "uavform", None, 0))
    assert (worst / "report.md").is_file() and list((worst / "figures").glob("*.png"))
    assert "no cell flew" in text  # the broken planner has no worst cell to draw
    printed = capsys.readouterr().out
    assert "uavform: 1/1 ok (100.0 %)" in printed


def test_bad_input_is_refused_before_anything_is_written(planners, tmp_path, capsys):
    out = tmp_path / "s"
    assert main(["suite", str(tmp_path / "missing.toml"), "--out", str(out)]) == 2
    assert main(["suite", str(SMALL), "--planner", "nosuch", "--out", str(out)]) == 2
    assert main(["suite", "gen:nosuch:1", "--out", str(out)]) == 2
    assert main(["suite", str(SMALL), str(SMALL), "--out", str(out)]) == 2  # a name twice
    assert not out.exists()
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 4 and all(line.startswith("uavform: error:") for line in err)
    assert "missing.toml" in err[0] and "nosuch" in err[1] and "nosuch" in err[2]
    other = tmp_path / "other"
    other.mkdir()
    (other / "keep.txt").write_text("mine")
    assert main(["suite", str(SMALL), "--out", str(other)]) == 2  # not a suite's folder
    assert (other / "keep.txt").read_text() == "mine" and len(list(other.iterdir())) == 1


def test_a_suite_grows_by_a_planner_and_refuses_another_suites_folder(planners, tmp_path,
                                                                        capsys):  # fmt: skip
    out = tmp_path / "s"
    mine = ["-q", "suite", str(SMALL), "--no-figures", "--out", str(out)]
    assert main([*mine, "--planner", f"{planners}:plan"]) in (0, 1)
    first = cell_folder(out, CellKey("small", f"{planners}:plan", None, 0)) / CELL
    stamp = first.stat().st_mtime_ns
    assert main([*mine, "--planner", f"{planners}:plan", "--planner", "uavform"]) in (0, 1)
    assert first.stat().st_mtime_ns == stamp  # read back, not run again
    assert [r["planner"] for r in _rows(out)] == [f"{planners}:plan", "uavform"]
    held = json.loads((out / "suite.json").read_text())
    assert held["planners"] == [f"{planners}:plan", "uavform"]
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()}
    assert main([*mine, "--planner", "uavform", "--runs", "2"]) == 2  # other runs: refused
    assert "--runs 1" in capsys.readouterr().err
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()} == before


# ---- the leaderboard from rows alone ----------------------------------------------------------


def _row(planner, kind, outcome, formation, time_=100.0, **extra):
    return {"planner": planner, "kind": kind, "mission": f"{kind}-m", "outcome": outcome,
            "flown_formation_error_max": formation, "mission_time": time_,
            "tracking_error_max": 0.1, "failed_bounds": "", "folder": "cells/x", **extra}  # fmt: skip


def test_never_formed_counts_as_the_worst_and_errors_count_against_success():
    rows = [_row("a", "open", "ok", 0.5), _row("a", "open", "bound_failed", None),
            _row("a", "gates", "ok", 1.5), _row("a", "gates", "error", None, time_=None)]  # fmt: skip
    assert lb.success(rows, "a") == (2, 4)
    assert lb.success(rows, "a", "gates") == (1, 2)
    median, q90 = lb.quantiles([r for r in rows if r["planner"] == "a"],
                               "flown_formation_error_max")  # fmt: skip
    assert median == 1.5 and math.isinf(q90)  # 0.5, 1.5, inf over the 3 that flew
    worst = lb.worst_cell(rows, "a")
    assert worst["outcome"] == "bound_failed" and worst["flown_formation_error_max"] is None
    text = lb.markdown(rows, {"a": None})
    assert "| `a` | 2/4 (50.0 %) | 1.5 / never formed |" in text
    assert "| `a` | 1/2 | 1/2 |" in text  # per kind, in first-seen order: open, gates


def test_flatten_keeps_every_scalar_and_the_path_lengths():
    metrics = {"mission_time": 10.0, "path_length": {"lead": 3.0, "w1": 4.0},
               "plan_consistency_error": {"velocity": 0.1, "consistent": True},
               "bounds": [{"name": "x", "pass": False}], "per_uav": {"lead": {}},
               "stalled_at": {"time": 4.0, "seconds": 60.0}, "never_formed": ["w1"]}  # fmt: skip
    flat = lb.flatten(metrics)
    assert flat == {"path_length_leader": 3.0, "path_length_total": 7.0, "stalled_at": 4.0,
                    "mission_time": 10.0, "plan_consistency_error.velocity": 0.1,
                    "plan_consistency_error.consistent": True}  # fmt: skip


def test_the_progress_line_says_cells_failures_and_time_left():
    import io

    from harness.cli_suite import SuiteLine
    from harness.suite import SuiteProgress

    stream = io.StringIO()
    line = SuiteLine(enabled=True, tty=False, stream=stream)
    for done in range(1, 21):
        line(SuiteProgress(done, 20, done // 5, 3.0 * done, 3.0 * (20 - done)))
    lines = stream.getvalue().splitlines()
    assert len(lines) == 11  # the first cell, then one a tenth: not one a cell
    assert lines[-1] == "uavform: suite: 20/20 cells, 4 failed, about 0 s left (1 min 00 s elapsed)"


def test_a_flight_of_a_given_model_is_the_flight_of_a_built_one_bit_for_bit(setup_of):
    """The worker builds a mission's scene once and each flight copies it (``fly(model=)``):
    the same flight, and the given model left as it was (a disturbed plant's errors applied to
    the copy alone)."""
    import dataclasses

    import numpy as np

    from flight.bench import synthetic_plan
    from flight.loop import fly
    from mjcf.quadrotor import airframe
    from mjcf.scene import build_model

    setup = setup_of(SMALL)
    s = setup.scenario
    s = s.replace(disturbances=dataclasses.replace(s.disturbances, mass_error=0.05))
    plan = synthetic_plan(s, 6.0, distance=20.0)
    base = build_model(s, setup.world, frame=airframe(s.flight.quadrotor, resolve=s.resolve))
    masses = base.body_mass.copy()
    built = fly(s, plan, world=setup.world)
    given = fly(s, plan, world=setup.world, model=base)
    again = fly(s, plan, world=setup.world, model=base)
    for name in ("p", "v", "rpy", "rotor_speed"):
        assert np.array_equal(getattr(built, name), getattr(given, name))
        assert np.array_equal(getattr(given, name), getattr(again, name))
    assert np.array_equal(base.body_mass, masses)  # the mass error went to the copies


def test_the_bench_replays_each_cells_physics_and_keeps_its_recording(planners, tmp_path):
    """``uavform bench``'s reference (``harness.suite.bench.Replays``): each cell's flight
    replayed, ``mj_step`` alone, to its recording's final state bit for bit; asked again (the
    next round) it replays the recording it kept, to the same state; hovering on request."""
    from harness.suite import run_suite
    from harness.suite.bench import Replays

    out = tmp_path / "s"
    rows = run_suite([str(SMALL)], [f"{planners}:plan"], out=out, workers=1, figures=False).rows
    with Replays(1) as replays:
        first = replays.times(out, rows, hover=True)
        again = replays.times(out, rows)
    assert [b["same"] for b in first + again] == [True, True]
    assert first[0]["replay"] > 0 and first[0]["hover"] > 0 and again[0]["hover"] is None

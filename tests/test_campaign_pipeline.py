"""Campaigns of real runs (the planner and MuJoCo flights): rows, backends, the CLI.

The default suite flies a short 3-UAV mission (about a minute of flight, a few seconds of wall
time per run); the paper's simple scenario, a minute or more per run, is marked slow.
"""

from __future__ import annotations

import csv
import math
import tomllib
from pathlib import Path

import pytest

from harness.campaign.runner import run_campaign
from harness.cli import main
from harness.setup import load_scenario, scenario_from_dict

ROOT = Path(__file__).resolve().parents[1]

SHORT = {
    "name": "short_wind",
    "seed": 21,
    "world": {"x": [0.0, 900.0], "y": [0.0, 900.0], "z": [0.0, 400.0]},
    "terrain": {"kind": "flat", "resolution": 25.0, "clearance": 30.0},
    # spacing 60 m: beyond the 40 m UAV exclusion radius (2 x separation), or nothing is scored
    "formation": {"shape": "herringbone", "spacing": 60.0, "angle_deg": 120.0},
    "uav": [
        {"name": "lead", "start": [150.0, 150.0, 150.0]},
        {"name": "w1", "start": [120.0, 150.0, 150.0]},
        {"name": "w2", "start": [150.0, 120.0, 150.0]},
    ],
    "target": {"position": [450.0, 450.0, 180.0]},
    "campaign": {
        "wind_speed": [0.0, 6.0],
        "gust_sigma": [0.0, 1.0],
        "mass_error": [-0.05, 0.05],
        "noise_position": [0.0, 0.05],
        "start_jitter": [0.0, 0.5],
        "timeout": 600.0,
    },
}


def rows_of(out: Path) -> list[dict[str, str]]:
    with open(out / "runs.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def without_wall(rows):
    return [{k: v for k, v in row.items() if k != "wall_s"} for row in rows]


@pytest.fixture(scope="module")
def local_short(tmp_path_factory):
    out = tmp_path_factory.mktemp("campaign") / "local"
    summary = run_campaign(scenario_from_dict(SHORT), runs=4, out=out, workers=2)
    return summary, out


def test_four_real_runs_give_four_scored_rows(local_short):
    summary, out = local_short
    rows = rows_of(out)
    assert [r["index"] for r in rows] == ["0", "1", "2", "3"]
    assert [int(r["seed"]) for r in rows] == [21, 22, 23, 24]
    for r in rows:
        assert r["status"] in ("ok", "bound_failed"), r["error"] or r["failed_bounds"]
        assert math.isfinite(float(r["tracking_error_max"]))
        assert 0.0 <= float(r["wind_speed"]) <= 6.0
    # The plan is shared: its planned formation error is the same in every row; the flights differ.
    assert len({r["formation_error_max"] for r in rows}) == 1
    assert len({r["tracking_error_max"] for r in rows}) == 4
    assert summary["runs"] == 4 and summary["status_counts"]["error"] == 0


@pytest.mark.ray
def test_ray_gives_the_rows_of_the_local_pool(local_short, tmp_path):
    pytest.importorskip("ray", reason="the ray extra is not installed (pip install 'uavform[ray]')")
    _, local = local_short
    run_campaign(scenario_from_dict(SHORT), runs=4, backend="ray", workers=2, out=tmp_path / "ray")
    assert without_wall(rows_of(tmp_path / "ray")) == without_wall(rows_of(local))


def test_cli_campaign_writes_refuses_and_resumes(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text(_toml(SHORT))
    out = tmp_path / "c"
    argv = ["--quiet", "campaign", str(path), "--runs", "1", "--out", str(out)]

    def verdict() -> int:  # 0 when every run held its bounds, 1 when one failed
        return 0 if all(r["status"] == "ok" for r in rows_of(out)) else 1

    assert main(argv) == verdict()
    assert len(rows_of(out)) == 1
    assert main(argv) == 2  # an earlier campaign's folder is not overwritten
    assert main([*argv[:3], "--runs", "2", "--out", str(out), "--resume"]) == verdict()
    assert len(rows_of(out)) == 2
    assert (out / "figures" / "error_vs_wind.png").exists()


@pytest.mark.slow
@pytest.mark.ray
def test_simple_scenario_four_runs_same_on_both_backends(tmp_path):
    pytest.importorskip("ray", reason="the ray extra is not installed (pip install 'uavform[ray]')")
    scenario = load_scenario(ROOT / "scenarios" / "simple_wind.toml")
    rows = {}
    for backend in ("local", "ray"):
        summary = run_campaign(scenario, runs=4, backend=backend, workers=2, out=tmp_path / backend)
        rows[backend] = rows_of(tmp_path / backend)
        assert len(rows[backend]) == 4
        assert summary["status_counts"]["error"] == summary["status_counts"]["timeout"] == 0
    assert without_wall(rows["local"]) == without_wall(rows["ray"])


def _toml(data: dict) -> str:
    """The few TOML shapes SHORT uses (tables of numbers, lists, strings; arrays of tables)."""

    def value(v):
        if isinstance(v, str):
            return f'"{v}"'
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(v)

    lines = [f"{k} = {value(v)}" for k, v in data.items() if not isinstance(v, dict | list)]
    for k, v in data.items():
        if isinstance(v, dict):
            lines += [f"[{k}]", *(f"{kk} = {value(vv)}" for kk, vv in v.items())]
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            for item in v:
                lines += [f"[[{k}]]", *(f"{kk} = {value(vv)}" for kk, vv in item.items())]
    text = "\n".join(lines) + "\n"
    assert tomllib.loads(text) == data
    return text

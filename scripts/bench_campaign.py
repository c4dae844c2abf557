"""Parallel efficiency of a campaign on the local backend: 2 worker processes against 1.

The same N-run campaign (real plans and MuJoCo flights of a short windy mission) is run on one
process and on two, in this one process, alternated ``repeats`` times: efficiency =
T1 / (2 * T2), T_w the fastest wall time of the campaign on w workers. The plan is computed once
beforehand and handed to every campaign (``plan_s`` reports it), so the number measures the
campaign's parallel part: pool start-up, the runs, the table and the figures. On a shared
machine, run it when it is quiet (``load_average_1min`` is reported beside the result).

    python scripts/bench_campaign.py [--quick] [--runs N] [--repeats R]
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys
import tempfile
import time
from pathlib import Path


def bench_scenario(quick: bool = False):
    """A 3-UAV mission over flat ground under a 5 m/s wind with gusts: about 60 s flown (its
    checked ``contract.setup.Setup``)."""
    from contract.scenario import parse_scenario
    from harness.setup import load_setup

    reach = 300.0 if quick else 600.0  # m, leader's run east and north
    scenario = parse_scenario(
        {
            "name": "bench_campaign",
            "seed": 5,
            "world": {"x": [0.0, 1200.0], "y": [0.0, 1200.0], "z": [0.0, 500.0]},
            "terrain": {"kind": "flat", "resolution": 25.0, "clearance": 30.0},
            # 60 m: beyond the 40 m UAV exclusion radius (2 x separation) of the formation score
            "formation": {"shape": "herringbone", "spacing": 60.0, "angle_deg": 120.0},
            "uav": [
                {"name": "lead", "start": [150.0, 150.0, 150.0]},
                {"name": "w1", "start": [120.0, 150.0, 150.0]},
                {"name": "w2", "start": [150.0, 120.0, 150.0]},
            ],
            "target": {"position": [150.0 + reach, 150.0 + reach, 200.0]},
            "campaign": {"wind_speed": [5.0, 5.0], "gust_sigma": [1.0, 1.0], "timeout": 900.0},
        },
        base_dir=".",
        source="<bench_campaign>",
        default_name="scenario",
    )
    return load_setup(scenario)


def measure(quick: bool = False, runs: int | None = None, repeats: int | None = None) -> dict:
    """{"efficiency", "t1_s", "t2_s", ...}: the fastest of ``repeats`` alternated campaigns."""
    from harness.campaign.runner import plan_key, plan_scenario

    setup = bench_scenario(quick)
    runs = runs or (4 if quick else 8)
    repeats = repeats or (1 if quick else 2)
    t0 = time.perf_counter()
    plan = plan_scenario(setup)
    plan_s = time.perf_counter() - t0
    key = plan_key(setup.scenario)

    def cached(s):
        assert plan_key(s.scenario) == key
        return plan

    times, run_s, ok = campaigns(setup, cached, runs=runs, repeats=repeats)
    t1, t2 = min(times[1]), min(times[2])
    return {
        "table": table(setup.scenario, runs, t1, t2),
        "runs": runs,
        "repeats": repeats,
        "cores": len(os.sched_getaffinity(0))
        if hasattr(os, "sched_getaffinity")
        else os.cpu_count(),
        "load_average_1min": os.getloadavg()[0],
        "plan_s": plan_s,
        "t1_s": t1,
        "t2_s": t2,
        "efficiency": t1 / (2.0 * t2),
        "t1_all_s": times[1],
        "t2_all_s": times[2],
        "run_s_mean_1": run_s[1],
        "run_s_mean_2": run_s[2],
        "ok": ok,
    }


def campaigns(setup, plan_fn, *, runs: int, repeats: int) -> tuple[dict, dict, dict]:
    """The campaign on 1 and 2 workers, alternated ``repeats`` times: per worker count, the
    wall times, each campaign's mean run time and its count of runs ok."""
    from harness.campaign.runner import run_campaign

    times: dict[int, list[float]] = {1: [], 2: []}
    run_s: dict[int, list[float]] = {1: [], 2: []}
    ok: dict[int, list[int]] = {1: [], 2: []}
    with tempfile.TemporaryDirectory(prefix="bench_campaign-") as tmp:
        for n in range(repeats):
            for workers in (1, 2) if n % 2 == 0 else (2, 1):  # alternated: drift hits both
                out = Path(tmp) / f"w{workers}-{n}"
                t0 = time.perf_counter()
                summary = run_campaign(setup, runs=runs, workers=workers, out=out, _plan_fn=plan_fn)
                times[workers].append(time.perf_counter() - t0)
                with open(out / "runs.csv", newline="") as fh:
                    wall = [float(row["wall_s"]) for row in csv.DictReader(fh)]
                run_s[workers].append(sum(wall) / len(wall))
                ok[workers].append(summary["ok"])
    return times, run_s, ok


def table(scenario, runs: int, t1: float, t2: float) -> list[dict]:
    """The performance table's row."""
    from harness.bench import row

    return [
        row(
            f"a campaign of {runs} runs ({len(scenario.uav)} UAVs each), 2 worker processes "
            "against 1",
            f"{t2:.1f} s against {t1:.1f} s: parallel efficiency {t1 / (2.0 * t2):.0%}",
            t2 / t1,
            dt=scenario.flight.physics_dt,
            uavs=len(scenario.uav),
            worlds=runs,
            aim="efficiency >= 85 %",
        )
    ]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="a shorter mission and 4 runs")
    p.add_argument("--runs", type=int, default=None, help="runs per campaign (default 8, quick 4)")
    p.add_argument("--repeats", type=int, default=None, help="campaigns per worker count (2)")
    args = p.parse_args(argv)
    result = measure(quick=args.quick, runs=args.runs, repeats=args.repeats)
    print(json.dumps(result, indent=2))
    print(f"parallel efficiency (2 workers vs 1): {result['efficiency']:.1%}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Parallel efficiency of a campaign on the local backend: 2 worker processes against 1.

The same N-run campaign (real plans and MuJoCo flights of a short windy mission) is run on one
process and on two, in this one process, one after the other: efficiency = T1 / (2 * T2), T_w
the campaign's wall time on w workers. The plan is computed once beforehand and handed to both
campaigns (``plan_s`` reports it), so the number measures the campaign's parallel part: pool
start-up, the runs, the table and the figures. On a shared machine, run it when it is quiet.

    python scripts/bench_campaign.py [--quick] [--runs N]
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
from typing import Any


def bench_scenario(quick: bool = False):
    """A 3-UAV mission over flat ground under a 5 m/s wind with gusts: about 60 s flown."""
    from uavform.scenario import scenario_from_dict

    reach = 300.0 if quick else 600.0  # m, leader's run east and north
    return scenario_from_dict(
        {
            "name": "bench_campaign",
            "seed": 5,
            "world": {"x": [0.0, 1200.0], "y": [0.0, 1200.0], "z": [0.0, 500.0]},
            "terrain": {"kind": "flat", "resolution": 25.0, "clearance": 30.0},
            "formation": {"shape": "herringbone", "spacing": 40.0, "angle_deg": 120.0},
            "uav": [
                {"name": "lead", "start": [150.0, 150.0, 150.0]},
                {"name": "w1", "start": [120.0, 150.0, 150.0]},
                {"name": "w2", "start": [150.0, 120.0, 150.0]},
            ],
            "target": {"position": [150.0 + reach, 150.0 + reach, 200.0]},
            "campaign": {"wind_speed": [5.0, 5.0], "gust_sigma": [1.0, 1.0], "timeout": 900.0},
        },
        source="<bench_campaign>",
    )


def measure(quick: bool = False, runs: int | None = None) -> dict[str, Any]:
    """{"runs", "t1_s", "t2_s", "efficiency", "plan_s", "run_s_mean"} on this machine."""
    from harness.campaign import plan_key, plan_scenario, run_campaign

    scenario = bench_scenario(quick)
    runs = runs or (4 if quick else 8)
    t0 = time.perf_counter()
    plan = plan_scenario(scenario)
    plan_s = time.perf_counter() - t0
    key = plan_key(scenario)

    def cached(s):
        assert plan_key(s) == key
        return plan

    times, summaries = {}, {}
    with tempfile.TemporaryDirectory(prefix="bench_campaign-") as tmp:
        for workers in (1, 2):
            t0 = time.perf_counter()
            summaries[workers] = run_campaign(
                scenario,
                runs=runs,
                workers=workers,
                out=Path(tmp) / f"w{workers}",
                _plan_fn=cached,
            )
            times[workers] = time.perf_counter() - t0
            with open(Path(tmp) / f"w{workers}" / "runs.csv", newline="") as fh:
                wall = [float(row["wall_s"]) for row in csv.DictReader(fh)]
            summaries[workers]["run_s_mean"] = sum(wall) / len(wall)
    return {
        "runs": runs,
        "cores": len(os.sched_getaffinity(0))
        if hasattr(os, "sched_getaffinity")
        else os.cpu_count(),
        "plan_s": plan_s,
        "t1_s": times[1],
        "t2_s": times[2],
        "efficiency": times[1] / (2.0 * times[2]),
        "run_s_mean_1": summaries[1]["run_s_mean"],
        "run_s_mean_2": summaries[2]["run_s_mean"],
        "ok": [summaries[1]["ok"], summaries[2]["ok"]],
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="a shorter mission and 4 runs")
    p.add_argument("--runs", type=int, default=None, help="runs per campaign (default 8, quick 4)")
    args = p.parse_args(argv)
    result = measure(quick=args.quick, runs=args.runs)
    print(json.dumps(result, indent=2))
    print(f"parallel efficiency (2 workers vs 1): {result['efficiency']:.1%}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

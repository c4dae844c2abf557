"""A suite's wall time against the physics' limit: ``uavform suite gen:open:1-12 --planner
uavform --planner paper`` (24 cells) on 2 workers, against the sum of its cells' bare
``mj_step`` time, planning CPU and scoring CPU, divided by the 2 cores.

- suite: ``harness.suite.run_suite`` in this process, from the missions' drawing to the
  leaderboard's csv and md (``figures=False``: the worst cells' figures and leaderboard.png,
  timed apart afterwards, are drawing, not the suite's cells);
- reference: each cell's planning CPU and scoring CPU (its ``cell.json``: process CPU seconds in
  the worker), and its bare physics: the very flight's ``mj_step`` calls replayed from compiled
  code on its model, its recorded inputs written per tick, nothing else
  (``harness.suite.bench.bare_times``: the replay's final state equals the flight's bit for
  bit), timed in 2 worker processes two at a time, so that the reference shares the machine the
  way the suite did; the hovering ``mj_step`` loop over the same seconds is reported beside it
  (``ratio_to_hover``), the floor of a flight that never tilts;
- ratio: suite wall / ((bare + plan CPU + score CPU) / 2); the aim is at most 1.3.

    python scripts/bench_suite.py [--quick]     # --quick: gen:open:1-4 (8 cells)
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

WORKERS = 2
PLANNERS = ("uavform", "paper")


def measure(quick: bool = False) -> dict:
    from harness.suite import run_suite
    from harness.suite.cells import read_cell

    spec = "gen:open:1-4" if quick else "gen:open:1-12"
    with tempfile.TemporaryDirectory(prefix="bench_suite-") as tmp:
        out = Path(tmp) / "suite"
        t0 = time.perf_counter()
        result = run_suite([spec], list(PLANNERS), out=out, workers=WORKERS, figures=False)
        suite_s = time.perf_counter() - t0
        cells = [read_cell(out / r["folder"]) for r in result.rows]
        t1 = time.perf_counter()
        from harness.suite.runner import finish

        keys = _keys(result)
        finish(out, keys, figures=True)
        figures_s = time.perf_counter() - t1
        from harness.suite.bench import bare_times

        physics = bare_times(out, result.rows, WORKERS)
    bare = [b["replay"] for b in physics]
    hover = sum(b["hover"] for b in physics)
    plan = sum(c["plan_cpu_s"] for c in cells)
    score = sum(c["score_cpu_s"] for c in cells)
    loop = sum(c["fly_loop_s"] for c in cells)
    reference = (sum(bare) + plan + score) / WORKERS
    ok = sum(r["outcome"] == "ok" for r in result.rows)
    return {
        "table": table(spec, len(cells), suite_s, reference, sum(bare), plan, score, figures_s),
        "spec": spec, "planners": list(PLANNERS), "cells": len(cells), "workers": WORKERS,
        "cores": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
        "load_average_1min": os.getloadavg()[0], "suite_s": suite_s, "reference_s": reference,
        "ratio": suite_s / reference, "bare_mj_step_s": sum(bare), "plan_cpu_s": plan,
        "score_cpu_s": score, "fly_loop_s": loop,
        "fly_setup_s": sum(c["fly_setup_s"] for c in cells), "figures_s": figures_s,
        "cells_ok": ok, "simulated_s": sum(c["flown_s"] for c in cells),
        "hover_mj_step_s": hover, "replays_same": sum(b["same"] for b in physics),
        "ratio_to_hover": suite_s / ((hover + plan + score) / WORKERS),
    }  # fmt: skip


def _keys(result):
    from harness.suite.cells import CellKey

    return [CellKey(r["mission"], r["planner"], None, int(r["run"])) for r in result.rows]


def table(spec, cells, suite_s, reference, bare, plan, score, figures_s) -> list[dict]:
    from harness.bench import row

    return [
        row(
            f"a suite of {cells} cells (`{spec}` under `uavform` and `paper`) on {WORKERS} "
            "workers, against its cells' bare `mj_step`, planning CPU and scoring CPU over the "
            "cores",
            f"{suite_s:.1f} s wall against {reference:.1f} s (bare mj_step {bare:.1f} s, "
            f"planning {plan:.1f} s, scoring {score:.1f} s CPU, over {WORKERS} cores); the "
            f"leaderboard's figures and the worst cells drawn afterwards: {figures_s:.1f} s",
            suite_s / reference,
            dt=0.002,
            worlds=cells,
            aim="<= 1.3x",
        )
    ]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="gen:open:1-4: 8 cells")
    args = p.parse_args(argv)
    result = measure(quick=args.quick)
    print(json.dumps(result, indent=2))
    print(f"suite / reference: {result['ratio']:.2f}x", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""A suite's wall time against the physics' limit: ``uavform suite gen:open:1-12 --planner
uavform --planner paper`` (24 cells) on 2 workers, against the sum of its cells' bare
``mj_step`` time, planning CPU and scoring CPU, divided by the 2 cores.

Rounds, alternated (``ROUNDS``; a shared machine's speed drifts by 10-20 % over minutes, and a
round's suite and its reference run back to back, so that a drift hits both):

- suite: ``harness.suite.run_suite`` in a fresh Python process (``--round``), as ``uavform
  suite`` runs it: its forkserver started and its workers forked by the call, the clock from
  the call's start (its modules imported before) to the leaderboard's csv and md
  (``figures=False``: the worst cells' figures and leaderboard.png, timed apart after the last
  round, are drawing, not the suite's cells);
- reference: each cell's planning CPU and scoring CPU (its ``cell.json``: process CPU seconds
  in the worker), and its bare physics: the very flight's ``mj_step`` calls replayed from
  compiled code on its model, its recorded inputs written per tick, nothing else
  (``harness.suite.bench.Replays``: the replay's final state equals the recording's bit for
  bit; the recording made once, in the first round), timed in 2 processes two at a time, so
  that the reference shares the machine the way the suite did; in the first round the hovering
  ``mj_step`` loop over the same seconds beside it (``ratio_to_hover``), the floor of a flight
  that never tilts;
- ratio: suite wall / ((bare + plan CPU + score CPU) / 2) per round; the row's ratio is the
  median of the rounds' (each round's in ``rounds``); the aim is at most 1.3. Every round flies
  the same cells (``rounds_same_rows``: their rows equal, timings aside).

    python scripts/bench_suite.py [--quick]     # --quick: gen:open:1-4 (8 cells), 2 rounds
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

WORKERS = 2
PLANNERS = ("uavform", "paper")
ROUNDS = 3  # (--quick: 2)


def measure(quick: bool = False) -> dict:
    from harness.suite.bench import Replays

    spec = "gen:open:1-4" if quick else "gen:open:1-12"
    rounds, digests = [], set()
    with tempfile.TemporaryDirectory(prefix="bench_suite-") as tmp, Replays(WORKERS) as replays:
        for r in range(2 if quick else ROUNDS):
            out = Path(tmp) / f"suite-{r}"
            suite_s, rows = _suite_round(spec, out)
            rounds.append(_reference(rows, suite_s, replays.times(out, rows, hover=r == 0)))
            digests.add(_digest(rows))
        figures_s = _figures(out, rows)
    first = rounds[0]
    ratio = statistics.median(r["ratio"] for r in rounds)
    median = {k: statistics.median(r[k] for r in rounds) for k in ("suite_s", "reference_s")}
    return {
        "table": table(spec, len(rows), median, ratio, first, [r["ratio"] for r in rounds],
                       figures_s),
        "spec": spec, "planners": list(PLANNERS), "cells": len(rows), "workers": WORKERS,
        "cores": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
        "load_average_1min": os.getloadavg()[0], "ratio": ratio, **median,
        "rounds": rounds, "rounds_same_rows": len(digests) == 1,
        "figures_s": figures_s, "cells_ok": sum(r["outcome"] == "ok" for r in rows),
        "hover_mj_step_s": first["hover_mj_step_s"],
        "ratio_to_hover": first["suite_s"] / first["hover_reference_s"],
    }  # fmt: skip


def _suite_round(spec: str, out: Path) -> tuple[float, list[dict]]:
    """One suite in a fresh process (this script's ``--round``): its wall seconds and rows."""
    cmd = [sys.executable, __file__, "--round", spec, str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode not in (0, 1):  # 1: some cell failed its bounds (the paper's: all)
        raise RuntimeError(f"the suite round failed ({done.returncode}): {done.stderr[-2000:]}")
    answer = json.loads(done.stdout.strip().splitlines()[-1])
    return answer["suite_s"], answer["rows"]


def _round(spec: str, out: str) -> int:
    from harness.suite import run_suite

    t0 = time.perf_counter()
    result = run_suite([spec], list(PLANNERS), out=out, workers=WORKERS, figures=False)
    suite_s = time.perf_counter() - t0
    print(json.dumps({"suite_s": suite_s, "rows": result.rows}))
    return 0 if result.passed else 1


def _reference(rows: list[dict], suite_s: float, physics: list[dict]) -> dict:
    """A round's figures: the suite's wall, the reference and their ratio (the cells' costs
    from their rows: ``cell.json``'s, as the leaderboard reads them)."""
    total = {k: sum(r[k] for r in rows) for k in
             ("plan_cpu_s", "score_cpu_s", "fly_loop_s", "fly_setup_s", "flown_s")}  # fmt: skip
    bare = sum(b["replay"] for b in physics)
    plan, score = total["plan_cpu_s"], total["score_cpu_s"]
    reference = (bare + plan + score) / WORKERS
    hover = sum(b["hover"] for b in physics) if physics[0]["hover"] is not None else None
    return {
        "suite_s": suite_s, "reference_s": reference, "ratio": suite_s / reference,
        "bare_mj_step_s": bare, "plan_cpu_s": plan, "score_cpu_s": score,
        "fly_loop_s": total["fly_loop_s"], "fly_setup_s": total["fly_setup_s"],
        "simulated_s": total["flown_s"],
        "replays_same": sum(b["same"] for b in physics), "hover_mj_step_s": hover,
        "hover_reference_s": None if hover is None else (hover + plan + score) / WORKERS,
    }  # fmt: skip


def _digest(rows: list[dict]) -> str:
    """The rows without their timing columns, as one text (equal rows, equal texts)."""
    from harness.suite.leaderboard import TIMING_COLUMNS

    kept = [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]
    return json.dumps(kept, sort_keys=True, default=str)


def _figures(out: Path, rows: list[dict]) -> float:
    """Seconds to draw the last round's leaderboard figures and worst cells."""
    from harness.suite.cells import CellKey
    from harness.suite.runner import finish

    keys = [CellKey(r["mission"], r["planner"], None, int(r["run"])) for r in rows]
    t0 = time.perf_counter()
    finish(out, keys, figures=True)
    return time.perf_counter() - t0


def table(spec, cells, median, ratio, first, ratios, figures_s) -> list[dict]:
    from harness.bench import row

    each = ", ".join(f"{x:.2f}x" for x in ratios)
    return [
        row(
            f"a suite of {cells} cells (`{spec}` under `uavform` and `paper`) on {WORKERS} "
            "workers, against its cells' bare `mj_step`, planning CPU and scoring CPU over the "
            "cores (the median of rounds alternated with their references)",
            f"{median['suite_s']:.1f} s wall against {median['reference_s']:.1f} s (medians of "
            f"{len(ratios)} rounds; the first: bare mj_step {first['bare_mj_step_s']:.1f} s, "
            f"planning {first['plan_cpu_s']:.1f} s, scoring {first['score_cpu_s']:.1f} s CPU, "
            f"over {WORKERS} cores); the rounds: {each}; the leaderboard's figures and the worst "
            f"cells drawn afterwards: {figures_s:.1f} s",
            ratio,
            dt=0.002,
            worlds=cells,
            aim="<= 1.3x",
        )
    ]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="gen:open:1-4: 8 cells, 2 rounds")
    p.add_argument("--round", nargs=2, metavar=("SPEC", "OUT"), help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.round:  # one round's suite, in this fresh process (measure)
        return _round(*args.round)
    result = measure(quick=args.quick)
    print(json.dumps(result, indent=2))
    print(
        f"suite / reference: {result['ratio']:.2f}x (rounds: "
        + ", ".join(f"{r['ratio']:.2f}x" for r in result["rounds"])
        + ")",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

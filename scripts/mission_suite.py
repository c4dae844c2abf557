"""Run generated missions through ``uavform run --no-video`` and tabulate the verdicts.

    python scripts/mission_suite.py gen:all:1000-1016 --out runs/missions [--workers 2]

Each mission (``harness.missions``: kind, seed) is written to OUT/missions/, run by the CLI's
own entry point (``harness.cli.main``, in a warm worker process: no start-up or JIT per
mission) into OUT/runs/NAME, and judged from the run's saved ``metrics.json`` alone: it passes
when the run exits 0 (every bound holds, planned and flown; no crash; no stall; the target
reached). The table (``OUT/missions.csv``, and a Markdown summary per kind on stdout) names
each failure's first failed bound and its reason. A mission already run (its metrics.json
exists) is read back, not run again: a killed suite continues where it stopped.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path


def _one(job):
    kind, seed, out = job
    import contextlib
    import io

    from harness.cli import main
    from harness.missions import generate, write_mission

    name = f"gen-{kind}-{seed}"
    folder, run = Path(out) / "missions", Path(out) / "runs" / name
    metrics = run / "metrics.json"
    t0 = time.time()
    rc = None
    if not metrics.exists():
        if not (folder / f"{name}.toml").exists():
            folder.mkdir(parents=True, exist_ok=True)
            write_mission(folder, generate(kind, seed))
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(io.StringIO()):
            rc = main(["run", str(folder / f"{name}.toml"), "--out", str(run), "--no-video"])
    row = {
        "mission": name,
        "kind": kind,
        "seed": seed,
        "rc": rc,
        "wall_s": round(time.time() - t0, 1),
    }
    if not metrics.exists():
        return {**row, "passed": False, "failed": "no metrics.json", "why": f"exit {rc}"}
    m = json.loads(metrics.read_text())
    bad = [b for b in m["bounds"] if not b["pass"]]
    row.update(
        passed=not bad,
        failed=" ".join(b["name"] for b in bad),
        why=next((b.get("why") or "" for b in bad if b.get("why")), "")[:160],
        formation_max=m.get("formation_error_max"),
        flown_formation_max=m.get("flown_formation_error_max"),
        tracking_max=m.get("tracking_error_max"),
    )
    return row


def main(argv=None) -> int:
    from harness.missions import parse_spec

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("specs", nargs="+", help="gen:KIND:SEEDS ...")
    ap.add_argument("--out", required=True)
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    a = ap.parse_args(argv)
    jobs = [(k, s, a.out) for spec in a.specs for k, s in parse_spec(spec)]
    Path(a.out).mkdir(parents=True, exist_ok=True)
    rows, t0 = [], time.time()
    with ProcessPoolExecutor(a.workers) as ex:
        for i, r in enumerate(ex.map(_one, jobs), 1):
            rows.append(r)
            fails = sum(not x["passed"] for x in rows)
            left = (time.time() - t0) / i * (len(jobs) - i)
            print(f"[{i}/{len(jobs)}] {r['mission']}: {'pass' if r['passed'] else 'FAIL ' + r['failed']}"
                  f"  ({fails} failed so far, ~{left:.0f} s left)", file=sys.stderr, flush=True)  # fmt: skip
    keys = list(dict.fromkeys(k for r in rows for k in r))  # every column, first seen first
    table = Path(a.out) / "missions.csv"
    part = table.with_suffix(".csv.part")  # written whole, then renamed: never half a table
    with open(part, "w", newline="") as f:
        w = csv.DictWriter(f, keys)
        w.writeheader()
        w.writerows(rows)
    part.replace(table)
    kinds = sorted({r["kind"] for r in rows}, key=[r["kind"] for r in rows].index)
    print("| kind | passed | failures (bound: reason) |\n| --- | --- | --- |")
    for k in kinds:
        rs = [r for r in rows if r["kind"] == k]
        fl = "; ".join(f"{r['seed']}: {r['failed']}" for r in rs if not r["passed"])
        print(f"| {k} | {sum(r['passed'] for r in rs)}/{len(rs)} | {fl} |")
    n = sum(r["passed"] for r in rows)
    print(f"| all | {n}/{len(rows)} ({100.0 * n / len(rows):.1f} %) | |")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The Performance table of docs/performance.md, regenerated from a ``uavform bench`` report.

    python scripts/perf_table.py BENCH.json            # print the Markdown table
    python scripts/perf_table.py BENCH.json --write docs/performance.md

Each benchmark's ``table`` rows (``harness.bench.row``) become lines of the table in the
report's order; the terrain benchmark, which has no rows of its own, gets one from its
figures. ``--write`` replaces what lies between the file's ``<!-- perf-table -->`` and
``<!-- /perf-table -->`` markers (atomically) and nothing else.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

BEGIN, END = "<!-- perf-table -->", "<!-- /perf-table -->"
HEADER = (
    "| what | measured | ratio | timestep | UAVs | worlds | aim |\n"
    "| --- | --- | --- | --- | --- | --- | --- |"
)


def terrain_rows(t: dict[str, Any]) -> list[dict[str, Any]]:
    """A row from ``scripts/bench_terrain.py``'s figures (it keeps no table of its own)."""
    from harness.bench import row

    if "vectorised_queries_per_s" not in t:
        return []
    acc = t.get("accuracy") or {}
    extra = (
        f", at most {acc['max_excess_m']:.3g} m above a {acc['brute_samples'] / 1e6:.1f} M-sample "
        "brute force"
        if acc
        else ""
    )
    return [
        row(
            "terrain + zones nearest-point queries, vectorised against a plain Python loop",
            f"{t['vectorised_queries_per_s'] / 1e6:.2f} M point-obstacle queries/s (CPU), "
            f"largest difference to the loop {t['loop_max_abs_difference_m']:.1e} m{extra}",
            t["loop_queries_per_s"] / t["vectorised_queries_per_s"],
            aim=">= 1 M/s",
        )
    ]


def rows_of(report: dict[str, Any]) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    for name, section in report.items():
        if not isinstance(section, dict):
            continue
        if isinstance(section.get("table"), list):
            rows += section["table"]
        elif name == "terrain":
            rows += terrain_rows(section)
    return rows


def _cell(value: Any, fmt: str = "{}") -> str:
    return "" if value is None else fmt.format(value).replace("|", "\\|")


def markdown(report: dict[str, Any]) -> str:
    """The table (header, one line a row) and a line saying where and how it was measured."""
    lines = [HEADER]
    for r in rows_of(report):
        ratio = "" if r.get("ratio") is None else f"{r['ratio']:.3g}x"
        lines.append(
            "| "
            + " | ".join(
                [
                    _cell(r["what"]),
                    _cell(r["measured"]),
                    ratio,
                    _cell(r.get("dt_s"), "{:g} s"),
                    _cell(r.get("uavs")),
                    _cell(r.get("worlds")),
                    _cell(r.get("aim")),
                ]
            )
            + " |"
        )
    m = report.get("machine", {})
    lines.append("")
    lines.append(
        f"`uavform bench{' --quick' if report.get('quick') else ''}` on {m.get('cpu_count', '?')}"
        f" cores (Python {m.get('python', '?')}, numpy {m.get('numpy', '?')}, MuJoCo "
        f"{m.get('mujoco', '?')}), load average {m.get('load_average_1min_at_start', '?')} at "
        "its start. A ratio is the figure over its reference, measured side by side in one process."
    )
    return "\n".join(lines) + "\n"


def replace_between_markers(text: str, table: str) -> str:
    if BEGIN not in text or END not in text or text.index(BEGIN) > text.index(END):
        raise ValueError(f"the file has no {BEGIN} ... {END} section")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return f"{head}{BEGIN}\n{table}{END}{tail}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("report", type=Path, help="a uavform bench --out JSON file")
    ap.add_argument(
        "--write",
        type=Path,
        default=None,
        help="a Markdown file with the markers (docs/performance.md)",
    )
    args = ap.parse_args(argv)
    table = markdown(json.loads(args.report.read_text()))
    if args.write is None:
        sys.stdout.write(table)
        return 0
    from contract.atomic import save_text

    save_text(args.write, replace_between_markers(args.write.read_text(), table))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

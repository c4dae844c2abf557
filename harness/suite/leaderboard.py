"""A suite's leaderboard, read from its cells' files alone: ``leaderboard.csv`` (a row per cell),
``leaderboard.md`` (per planner), the console's summary lines.

A row is the cell's identity (mission, kind, seed, planner, controller, run), its ``outcome``
(``harness.suite.cells``), the bounds it failed, its error, every scalar of its ``metrics.json``
(``path_length`` as the leader's and the sum of all UAVs'; the nested tables flattened as
``table.key``; the per-UAV table, the bounds table and the provenance left out), its costs
(``TIMING_COLUMNS``) and its folder. Nothing in a row comes from what the planner says of
itself: the metrics are the scorer's (``scoring``).

Per planner (``leaderboard.md``): the success rate (outcome ``ok``: every bound held) over all
its cells and per mission kind, and over the cells that flew, the median and the 90 % quantile
of the flown formation error (``flown_formation_error_max``; a cell whose wingmen never formed
counts as infinite: it is the worst, never a missing value), the tracking error
(``tracking_error_max``), the mission time, the path length (all UAVs), the flown jerk (rms),
the rotors' energy and the planning CPU time.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any

import numpy as np

from contract.atomic import save_text
from harness.run_folder import RunFolder

from .cells import OUTCOMES, SCENARIO_CONTROLLER, cell_folder, read_cell

CSV, MD, PNG = "leaderboard.csv", "leaderboard.md", "leaderboard.png"
IDENTITY = ("mission", "kind", "seed", "planner", "controller", "run")
TIMING_COLUMNS = (
    "plan_cpu_s", "plan_wall_s", "fly_setup_s", "fly_loop_s", "fly_loop_cpu_s", "score_cpu_s",
    "wall_s",
)  # fmt: skip
COSTS = (*TIMING_COLUMNS, "flown_s", "physics_dt")
SKIPPED = ("per_uav", "bounds", "planner", "controller", "path_length", "stalled_at")
# (column, heading, unit) of the per-planner table: each a median and a 90 % quantile
SUMMARY = (
    ("flown_formation_error_max", "formation error", "m"),
    ("tracking_error_max", "tracking error", "m"),
    ("mission_time", "mission time", "s"),
    ("path_length_total", "path length (all UAVs)", "km"),
    ("flown_jerk_rms", "jerk rms", "m/s^3"),
    ("rotor_energy", "rotor energy", "kJ"),
    ("plan_cpu_s", "planning CPU", "s"),
)
SCALE = {"path_length_total": 1e-3, "rotor_energy": 1e-3}


def read_rows(out: Path, keys) -> dict[Any, dict[str, Any]]:
    """The done cells' rows by key, in the keys' order (cells not done are left out)."""
    rows = {}
    for key in keys:
        row = read_row(out, key)
        if row is not None:
            rows[key] = row
    return rows


def read_row(out: Path, key) -> dict[str, Any] | None:
    """The cell's row from its files (None: it is not done)."""
    folder = cell_folder(out, key)
    cell = read_cell(folder)
    if cell is None:
        return None
    metrics = _metrics(folder)
    row = {c: cell.get(c) for c in IDENTITY}
    row["controller"] = row["controller"] or SCENARIO_CONTROLLER
    failed = [b["name"] for b in metrics.get("bounds", ()) if not b["pass"]]
    row.update(outcome=cell["outcome"], failed_bounds=" ".join(failed), error=cell["error"])
    row.update(flatten(metrics))
    row.update({c: cell.get(c) for c in COSTS})
    row["folder"] = str(folder.relative_to(out))
    return row


def _metrics(folder: Path) -> dict[str, Any]:
    import json

    try:
        return json.loads((folder / RunFolder.METRICS).read_text(encoding="utf-8"))
    except FileNotFoundError:
        return {}


def flatten(metrics: dict[str, Any]) -> dict[str, Any]:
    """The scalars of a ``metrics.json`` (the module's text)."""
    out: dict[str, Any] = {}
    lengths = metrics.get("path_length") or {}
    if metrics:
        out["path_length_leader"] = next(iter(lengths.values()), None)
        out["path_length_total"] = float(sum(lengths.values())) if lengths else None
        stall = metrics.get("stalled_at")
        out["stalled_at"] = None if stall is None else stall.get("time")
    for key, value in metrics.items():
        if key in SKIPPED:
            continue
        if isinstance(value, dict):
            out.update(
                {f"{key}.{k}": v for k, v in value.items() if not isinstance(v, dict | list)}
            )
        elif not isinstance(value, list):
            out[key] = value
    return out


def columns(rows: list[dict[str, Any]]) -> list[str]:
    """Every column, the identity and the outcome first, the costs and the folder last."""
    head = [*IDENTITY, "outcome", "failed_bounds", "error"]
    tail = [*COSTS, "folder"]
    middle = dict.fromkeys(k for r in rows for k in r if k not in head and k not in tail)
    return [*head, *middle, *tail]


def write_csv(out: Path, rows: list[dict[str, Any]]) -> None:
    """``leaderboard.csv`` of these rows, written whole and renamed into place."""
    header = columns(rows)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, header, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: _cell(row.get(k)) for k in header})
    save_text(out / CSV, buf.getvalue())


def _cell(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)  # every digit: the rows of two backends compare exactly
    return value


# ---- per planner ------------------------------------------------------------------------------


def value(row: dict[str, Any], column: str) -> float:
    v = row.get(column)
    if (
        column == "flown_formation_error_max"
        and (v is None or v == "")
        and row.get("mission_time") is not None
    ):
        return math.inf  # flew, never formed: the worst
    try:
        return float(v) * SCALE.get(column, 1.0)
    except (TypeError, ValueError):
        return math.nan


def quantiles(rows: list[dict[str, Any]], column: str) -> tuple[float, float]:
    """(median, 90 % quantile) of ``column`` over the rows that flew (inf counts, NaN not)."""
    flew = [r for r in rows if r["outcome"] not in ("error", "timeout")]
    values = np.array([value(r, column) for r in flew], float)
    values = values[~np.isnan(values)]
    if values.size == 0:
        return math.nan, math.nan
    q = np.quantile(values, [0.5, 0.9], method="inverted_cdf")  # a cell's own value, inf kept
    return float(q[0]), float(q[1])


def planners(rows) -> list[str]:
    return list(dict.fromkeys(r["planner"] for r in rows))


def kinds(rows) -> list[str]:
    return list(dict.fromkeys(r["kind"] for r in rows))


def success(rows, planner: str, kind: str | None = None) -> tuple[int, int]:
    """(cells ok, cells) of ``planner`` (of one mission kind)."""
    mine = [r for r in rows if r["planner"] == planner and (kind is None or r["kind"] == kind)]
    return sum(r["outcome"] == "ok" for r in mine), len(mine)


def worst_cell(rows, planner: str) -> dict[str, Any] | None:
    """The planner's worst cell that flew: its outcome first (``OUTCOMES``), then the largest
    formation error, then the largest tracking error."""
    flew = [r for r in rows if r["planner"] == planner and r.get("mission_time") is not None]
    if not flew:
        return None

    def badness(r):
        return (OUTCOMES.index(r["outcome"]), -value(r, "flown_formation_error_max"),
                -value(r, "tracking_error_max"))  # fmt: skip

    return min(flew, key=badness)


def _fmt(v: float, unit: str = "") -> str:
    """``v`` in 3 digits with its unit; NaN "n/a"; an infinite formation error "never formed"."""
    if math.isnan(v):
        return "n/a"
    if math.isinf(v):
        return "never formed"
    return f"{v:.3g}" + (f" {unit}" if unit else "")


def markdown(rows: list[dict[str, Any]], worst: dict[str, Path | None]) -> str:
    """``leaderboard.md``: the per-planner table, success per kind, the worst cells."""
    names, ks = planners(rows), kinds(rows)
    head = ["planner", "success", *(f"{h} [{u}] median / 90 %" for _, h, u in SUMMARY)]
    lines = ["# Leaderboard", "", _row(head), _row(["---"] * len(head))]
    for p in names:
        ok, n = success(rows, p)
        mine = [r for r in rows if r["planner"] == p]
        stats = [" / ".join(_fmt(q) for q in quantiles(mine, c)) for c, _, _ in SUMMARY]
        lines.append(_row([f"`{p}`", f"{ok}/{n} ({100.0 * ok / max(n, 1):.1f} %)", *stats]))
    lines += ["", "## Success by mission kind", "", _row(["planner", *ks]),
              _row(["---"] * (len(ks) + 1))]  # fmt: skip
    for p in names:
        lines.append(_row([f"`{p}`", *("{}/{}".format(*success(rows, p, k)) for k in ks)]))
    lines += ["", "## Outcomes", "", _row(["planner", *OUTCOMES]), _row(["---"] * 6)]
    for p in names:
        counts = [sum(r["planner"] == p and r["outcome"] == o for r in rows) for o in OUTCOMES]
        lines.append(_row([f"`{p}`", *map(str, counts)]))
    lines += ["", "## Each planner's worst cell", ""]
    for p in names:
        cell = worst_cell(rows, p)
        if cell is None:
            lines.append(f"- `{p}`: no cell flew")
            continue
        link = worst.get(p)
        where = f"[{cell['folder']}]({cell['folder']}/{link.name})" if link else cell["folder"]
        error = value(cell, "flown_formation_error_max")
        lines.append(f"- `{p}`: {cell['mission']} ({cell['outcome']}, formation error "
                     f"{_fmt(error, 'm')}, failed: "
                     f"{cell['failed_bounds'] or 'none'}): {where}")  # fmt: skip
    lines += ["", "Formation error: `flown_formation_error_max` (m) of the cells that flew; "
              "`never formed` counts as the worst. Success: outcome `ok`, every bound held. "
              "Planning CPU: the planner's process CPU seconds."]  # fmt: skip
    return "\n".join(lines) + "\n"


def _row(cells) -> str:
    return "| " + " | ".join(cells) + " |"


def summary_lines(rows: list[dict[str, Any]]) -> list[str]:
    """The console's top lines: each planner's success and its median errors, best first."""
    out = []
    ranked = sorted(
        planners(rows), key=lambda p: -success(rows, p)[0] / max(success(rows, p)[1], 1)
    )
    for p in ranked:
        ok, n = success(rows, p)
        mine = [r for r in rows if r["planner"] == p]
        form, _ = quantiles(mine, "flown_formation_error_max")
        track, _ = quantiles(mine, "tracking_error_max")
        time_, _ = quantiles(mine, "mission_time")
        out.append(f"{p:>20}: {ok}/{n} ok ({100.0 * ok / max(n, 1):.1f} %), median formation "
                   f"error {_fmt(form, 'm')}, tracking {_fmt(track, 'm')}, mission time "
                   f"{_fmt(time_, 's')}")  # fmt: skip
    return out

"""The table of a campaign: the columns of ``runs.csv``, its rows as exact text, the summary.

A row holds a run's index and seed, every value of its ``Disturbances`` (the wind also as a
horizontal speed and direction), the scalar metrics of ``scoring`` (metrics.json keys; ``path_length`` as
one ``path_length_<uav>`` column per UAV), the status, the names of the failed bounds, the
error message, and ``wall_s`` (the run's wall time: the only column that differs between two
campaigns of the same seeds). Floats are written by their shortest round-trip ``repr``, so a
row read back is bit for bit the row computed.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
from pathlib import Path
from typing import Any

import numpy as np

from contract.atomic import atomic_path
from contract.flight import Disturbances
from scoring.results import Scores

from .backends import RunTask

STATUSES = ("ok", "bound_failed", "crashed", "error", "timeout")
METRICS = (
    "tracking_error_max",
    "tracking_error_rms",
    "formation_error_max",
    "flown_formation_error_max",
    "formation_error_p95",
    "formation_error_p95_wingman",
    "formation_error_p95_pooled",
    "flown_formation_error_p95",
    "formation_excused_share",
    "formation_time",
    "min_separation",
    "min_clearance",
    "zone_penetration_max",
    "leader_arrival_error",
    "mission_time",
    "crashes",
    "reference_jerk_rms",
    "flown_jerk_rms",
    "rotor_energy",
)
QUANTILE_METRICS = (
    "tracking_error_max",
    "tracking_error_rms",
    "formation_error_max",
    "flown_formation_error_max",
)
QUANTILES = (0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0)


def classify(metrics: Scores | dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """A run's status from its scores (a ``Scores`` or its metrics.json dict), and the metric
    columns of its row (their metrics.json keys)."""
    if isinstance(metrics, Scores):
        metrics = metrics.to_json()
    values = {name: metrics.get(name) for name in METRICS}
    for uav, length in (metrics.get("path_length") or {}).items():
        values[f"path_length_{uav}"] = length
    failed = [row["name"] for row in metrics.get("bounds", ()) if not row["pass"]]
    values["failed_bounds"] = " ".join(failed)
    stall = metrics.get("stalled_at")
    values["stalled_at"] = None if stall is None else stall["time"]
    status = (
        "crashed" if (metrics.get("crashes") or 0) > 0 else ("bound_failed" if failed else "ok")
    )
    return status, values


# ---- rows -----------------------------------------------------------------------------


def perturbation_columns() -> list[str]:
    names = []
    for f in dataclasses.fields(Disturbances):
        if f.name == "wind":
            names += ["wind_x", "wind_y", "wind_z", "wind_speed", "wind_direction"]
        else:
            names.append(f.name)
    return names


def columns(scenario) -> list[str]:
    """The header of ``runs.csv`` for ``scenario`` (a ``Scenario``)."""
    paths = [f"path_length_{name}" for name in scenario.names]
    return [
        "index",
        "seed",
        *perturbation_columns(),
        *METRICS,
        *paths,
        "stalled_at",
        "status",
        "failed_bounds",
        "error",
        "wall_s",
    ]


def _cell(value: Any) -> str:
    """Exact text: floats by their shortest round-trip repr, None as an empty cell."""
    if value is None:
        return ""
    if isinstance(value, bool | np.bool_):
        return "true" if value else "false"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        return repr(float(value))
    return " ".join(str(value).split())  # one line


def _perturbations(d: Disturbances) -> dict[str, Any]:
    values = {f.name: getattr(d, f.name) for f in dataclasses.fields(d) if f.name != "wind"}
    wx, wy, wz = d.wind
    values.update(
        wind_x=wx,
        wind_y=wy,
        wind_z=wz,
        wind_speed=math.hypot(wx, wy),
        wind_direction=math.degrees(math.atan2(wy, wx)) % 360.0,
    )
    return values


def make_row(header: list[str], task: RunTask, outcome: dict[str, Any]) -> dict[str, str]:
    values = {
        "index": task.index,
        "seed": task.scenario.seed,
        **_perturbations(task.scenario.disturbances),
    }
    values.update(outcome["values"])
    values.update(status=outcome["status"], error=outcome["error"], wall_s=outcome["wall_s"])
    return {name: _cell(values.get(name)) for name in header}


def write_rows(path: Path, header: list[str], rows: dict[int, dict[str, str]]) -> None:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=header, lineterminator="\n")
    writer.writeheader()
    for index in sorted(rows):
        writer.writerow(rows[index])
    with atomic_path(path) as tmp:
        tmp.write_text(buffer.getvalue())


def read_rows(path: Path, header: list[str]) -> dict[int, dict[str, str]]:
    """The rows of a ``runs.csv`` by index; ValueError if its columns are not ``header``."""
    if not path.exists():
        return {}
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        if reader.fieldnames != header:
            raise ValueError("its columns are not this campaign's")
        return {int(row["index"]): row for row in reader}


# ---- the summary --------------------------------------------------------------------------------


def numeric(rows: dict[int, dict[str, str]]) -> dict[str, Any]:
    """Each column of the rows (ordered by index) as floats, NaN where empty; ``status`` as text."""
    ordered = [rows[i] for i in sorted(rows)]
    out: dict[str, Any] = {"status": [r["status"] for r in ordered]}
    for name in ordered[0] if ordered else ():
        if name in ("status", "failed_bounds", "error", "formation_error_p95_wingman"):
            continue
        out[name] = np.array([_float(r[name]) for r in ordered], dtype=float)
    return out


def _float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return math.nan


def summarise(
    rows: dict[int, dict[str, str]], *, backend: str, workers: int, out: Path
) -> dict[str, Any]:
    """``summary.json``: counts by status, the success rate, quantiles of the error metrics."""
    num = numeric(rows)
    counts = {status: num["status"].count(status) for status in STATUSES}
    quantiles: dict[str, Any] = {}
    for name in QUANTILE_METRICS:
        values = num.get(name, np.array([]))
        values = values[np.isfinite(values)]
        quantiles[name] = (
            {f"{q:g}": float(np.quantile(values, q)) for q in QUANTILES} if values.size else None
        )
    n = len(rows)
    return {
        "runs": n,
        "ok": counts["ok"],
        "success_rate": counts["ok"] / n if n else 0.0,
        "status_counts": counts,
        "quantiles": quantiles,
        "seeds": [int(num["seed"].min()), int(num["seed"].max())] if n else [],
        "seed_rule": "run i has seed scenario.seed + i",
        "backend": backend,
        "workers": workers,
        "out": str(out),
    }

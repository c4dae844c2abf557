"""``uavform bench``: the performance figures of the project, as one JSON document.

Each benchmark lives in ``scripts/bench_*.py`` with a ``measure(quick: bool) -> dict`` function
that times the fast path and its reference side by side in the same process, so that ratios
are meaningful on a shared, noisy machine. This module only collects them.

Each benchmark's ``table`` lists its rows of the Performance table (docs/performance.md) (``row``): what was
measured, the figure, the ratio to its reference, and the timestep, UAVs and worlds it was
measured with; ``scripts/perf_table.py`` turns a saved report into that Markdown table.
``write_report`` saves a report atomically and returns its text, so that a caller can print
the results even when the file cannot be written.
"""

from __future__ import annotations

import importlib.util
import platform
import time
from pathlib import Path
from typing import Any

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"
BENCHES = ("terrain", "planner", "flight", "preflight", "render", "campaign", "suite", "run")


def row(
    what: str,
    measured: str,
    ratio: float | None = None,
    *,
    dt: float | None = None,
    uavs: int | None = None,
    worlds: int | None = None,
    aim: str = "",
) -> dict[str, Any]:
    """One row of the Performance table. measured: the figure in words and units; ratio: the
    fast path over its side-by-side reference (None: no reference); dt: s, the physics (or
    planning) timestep; uavs, worlds: how many were simulated together; aim: the target."""
    return {
        "what": what,
        "measured": measured,
        "ratio": None if ratio is None else round(float(ratio), 4),
        "dt_s": dt,
        "uavs": uavs,
        "worlds": worlds,
        "aim": aim,
    }


def report_text(report: dict[str, Any]) -> str:
    """The report as indented JSON (what ``uavform bench`` prints and writes)."""
    import json

    return json.dumps(report, indent=2) + "\n"


def write_report(report: dict[str, Any], path: str | Path) -> str:
    """Save ``report_text(report)`` to ``path`` atomically (a temporary file renamed when
    whole: an interrupted write leaves the old file or none); return the text."""
    from contract.atomic import save_text

    text = report_text(report)
    save_text(path, text)
    return text


def _load(name: str):
    path = SCRIPTS / f"bench_{name}.py"
    if not path.exists():
        return None
    spec = importlib.util.spec_from_file_location(f"uavform_bench_{name}", path)
    module = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(module)
    return module


def run_bench(
    *,
    quick: bool = False,
    only: tuple[str, ...] = BENCHES,
    out: str | Path | None = None,
) -> dict[str, Any]:
    """Run every benchmark found; a failing one is reported under its name, not raised.

    out: the report so far is written there (``write_report``) after each benchmark, so an
    interruption keeps the finished ones; a failed write is noted under ``"out_error"`` and
    the benchmarks go on (the caller still has the report to print).
    """
    import os

    import mujoco
    import numpy

    report: dict[str, Any] = {
        "machine": {
            "python": platform.python_version(),
            "cpu": platform.processor() or platform.machine(),
            "cpu_count": os.cpu_count(),
            "numpy": numpy.__version__,
            "mujoco": mujoco.__version__,
            "load_average_1min_at_start": round(os.getloadavg()[0], 2),
        },
        "quick": quick,
    }
    for name in only:
        module = _load(name)
        if module is None or not hasattr(module, "measure"):
            report[name] = {"status": "missing", "script": str(SCRIPTS / f"bench_{name}.py")}
            continue
        t0 = time.perf_counter()
        try:
            report[name] = module.measure(quick=quick)
        except Exception as err:  # one broken benchmark must not hide the others
            report[name] = {"status": "error", "error": f"{type(err).__name__}: {err}"}
        report[name]["bench_wall_s"] = round(time.perf_counter() - t0, 3)
        if out is not None:
            try:
                write_report(report, out)
            except OSError as err:
                report["out_error"] = f"{out}: {err.strerror or err}"
    return report

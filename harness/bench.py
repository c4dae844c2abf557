"""``uavform bench``: the performance figures of the project, as one JSON document.

Each benchmark lives in ``scripts/bench_*.py`` with a ``measure(quick: bool) -> dict`` function
that times the fast path and its reference side by side in the same process, so that ratios
are meaningful on a shared, noisy machine. This module only collects them.
"""

from __future__ import annotations

import importlib.util
import platform
import time
from pathlib import Path
from typing import Any

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"
BENCHES = ("terrain", "planner", "flight", "render", "campaign")


def _load(name: str):
    path = SCRIPTS / f"bench_{name}.py"
    if not path.exists():
        return None
    spec = importlib.util.spec_from_file_location(f"uavform_bench_{name}", path)
    module = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(module)
    return module


def run_bench(*, quick: bool = False, only: tuple[str, ...] = BENCHES) -> dict[str, Any]:
    """Run every benchmark found; a failing one is reported under its name, not raised."""
    import mujoco
    import numpy

    report: dict[str, Any] = {
        "machine": {
            "python": platform.python_version(),
            "cpu": platform.processor() or platform.machine(),
            "numpy": numpy.__version__,
            "mujoco": mujoco.__version__,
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
    return report

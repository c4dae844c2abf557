"""Fresh-process probes of numba's JIT cost, for the benchmarks (``flight.bench.jit_cost``,
``scripts/bench_planner.py``): the same code run twice in new Python processes sharing one
empty numba cache directory, first cold (it compiles and writes the cache), then warm (it loads).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

__all__ = ["cold_and_warm"]


def cold_and_warm(code: str, root: str | Path) -> dict[str, str]:
    """{"cold": stdout, "warm": stdout} of ``python -c code`` run in ``root`` (on its path)."""
    out = {}
    with tempfile.TemporaryDirectory(prefix="uavform-numba-") as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache, "PYTHONPATH": str(root)}
        for kind in ("cold", "warm"):
            done = subprocess.run(
                [sys.executable, "-c", code],
                cwd=root,
                env=env,
                capture_output=True,
                text=True,
                check=True,
            )
            out[kind] = done.stdout
    return out

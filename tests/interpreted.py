"""Run a function of the project's source with numba's JIT disabled, in a fresh process.

The kernels are the one copy of each per-step equation; their reference is the same source run
interpreted (``NUMBA_DISABLE_JIT=1``: ``numba.njit`` then returns the Python function itself).
The flag is read when numba is imported, so the interpreted run is a subprocess:
``interpreted("flight.tick_kernel", "fn", *args)`` pickles the arguments, calls
``module.fn(*args)`` there and returns its pickled result (the arguments as they were left too,
for the kernels that write into their inputs).
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_CHILD = """
import importlib, pickle, sys
import numba
assert numba.config.DISABLE_JIT, "the interpreted run needs NUMBA_DISABLE_JIT=1"
with open(sys.argv[1], "rb") as f:
    module, name, args, kwargs = pickle.load(f)
fn = getattr(importlib.import_module(module), name)
out = fn(*args, **kwargs)
with open(sys.argv[2], "wb") as f:
    pickle.dump((out, args), f)
"""


def interpreted(module: str, name: str, *args, **kwargs):
    """``(result, args_after)`` of ``module.name(*args, **kwargs)`` run with the JIT disabled."""
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    with tempfile.TemporaryDirectory() as tmp:
        src, dst = Path(tmp, "in.pkl"), Path(tmp, "out.pkl")
        src.write_bytes(pickle.dumps((module, name, args, kwargs)))
        proc = subprocess.run(
            [sys.executable, "-c", _CHILD, str(src), str(dst)],
            cwd=ROOT,
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
        )
        if proc.returncode != 0:
            raise RuntimeError(f"interpreted {module}.{name} failed:\n{proc.stderr[-4000:]}")
        return pickle.loads(dst.read_bytes())

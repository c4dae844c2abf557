"""numba's compile of the flight's kernels on the idle core, while the planner runs.

A cold process (numba's cache empty: a fresh install, a changed kernel) compiles the flight's
kernel before its first tick, seconds of one core (``flight.bench.jit_cost``), and the planner
is single-threaded: on a 2-core machine one core idles while the planner plans. ``uavform run``
therefore starts ``python -m harness.jit_warm flight`` in the background before planning
(``start``): it compiles the kernels into numba's on-disk cache (``cache=True``) and exits.
Before flying, ``Warmup.wait`` waits for it; the flight then loads the kernels from the cache
(a fraction of a second) instead of compiling them. With the cache already filled the
background process only loads them (about half a second of the idle core) and nothing is
waited for.

Nothing depends on the background process for correctness: if it fails, is slow or cannot write
the cache, the flight compiles its kernels itself, as it would without it. It is the same
compile, by the same numba, of the same source files, with the same environment (the cache's
place: ``NUMBA_CACHE_DIR`` or the ``__pycache__`` beside the kernels).
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

__all__ = ["WAIT_S", "Warmup", "start"]

WAIT_S = 120.0  # s: waited at most before flying; past it the flight compiles on its own
_ROOT = str(Path(__file__).resolve().parents[1])
_TARGETS = ("flight", "planner")


class Warmup:
    """A background compile; ``wait()`` returns whether it finished well."""

    def __init__(self, proc: subprocess.Popen | None):
        self._proc = proc
        self.waited_s = 0.0

    def wait(self, timeout: float = WAIT_S) -> bool:
        if self._proc is None:
            return False
        t0 = time.perf_counter()
        try:
            code = self._proc.wait(timeout=max(0.0, timeout))
        except subprocess.TimeoutExpired:
            self.stop()
            return False
        finally:
            self.waited_s = time.perf_counter() - t0
        return code == 0

    def stop(self) -> None:
        if self._proc is not None and self._proc.poll() is None:
            self._proc.kill()
            self._proc.wait()

    def __enter__(self) -> Warmup:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def start(*targets: str) -> Warmup:
    """Compile the kernels of ``targets`` ("flight", "planner") in a background process; a
    ``Warmup`` whose process is None if none could be started."""
    for t in targets:
        if t not in _TARGETS:
            raise ValueError(f"unknown kernel set {t!r}: one of {_TARGETS}")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([_ROOT, *filter(None, [env.get("PYTHONPATH")])])
    try:
        proc = subprocess.Popen(
            [sys.executable, "-m", "harness.jit_warm", *targets],
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    except OSError:
        return Warmup(None)
    return Warmup(proc)


def _main(targets: list[str]) -> int:
    if "flight" in targets:
        from flight.compiled import warm

        warm()
    if "planner" in targets:
        from planner.compiled import warm as warm_planner

        warm_planner()
    return 0


if __name__ == "__main__":  # python -m harness.jit_warm flight [planner]
    sys.exit(_main(sys.argv[1:]))

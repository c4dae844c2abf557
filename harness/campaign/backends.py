"""Where the runs of a campaign execute: a local process pool, or Ray tasks.

Both backends run the same top-level worker function, ``context.execute(task)``: the context
(a campaign's ``WorkerContext``: the run function, the world, the plans; a suite's
``harness.suite.worker.SuiteContext``) is shipped once per worker (the pool's initializer,
``ray.put``), each task carries only what is its own (an ``index`` and a run's scenario, a suite
cell's names). A backend exposes ``slots`` (how many tasks it executes at once), ``submit(task)``,
``wait(timeout)`` (the outcomes that arrived) and ``abandon(indices)`` (kill tasks that ran past
their deadline); ``execute`` drives them, keeping at most ``slots`` tasks in flight so that a
task's deadline (``context.timeout`` s) counts from its start.

Timeouts, in two layers. In the worker, a run gets ``timeout`` seconds of wall time through
``SIGALRM`` (a Python-level interrupt: the planner and the flight loop return to Python at every
step); it raises ``RunTimeout`` and the run is recorded as "timeout". A run stuck where no signal
reaches it (inside one long C call, a dead worker) is abandoned by the parent a grace period
later: Ray cancels the task (``ray.cancel(force=True)`` kills its worker); the local pool, which
cannot kill one worker, is replaced by a fresh one and the other runs in flight are resubmitted
(they are deterministic, so their rows do not change).
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
import pickle
import queue
import re
import signal
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

from harness.mujoco_log import mujoco_log_off

log = logging.getLogger("uavform")

RAY_MISSING = "the ray backend needs Ray: pip install 'uavform[ray]'"
HARD_GRACE = 30.0  # s past the timeout before the parent abandons a task that does not answer


class RunTimeout(BaseException):
    """A run went past its timeout (a BaseException: a run's ``except Exception`` must not eat it)."""


@dataclass(frozen=True)
class WorkerContext:
    """What every run of a campaign shares; shipped once to each worker."""

    run_fn: Callable[[Any, Any], dict]  # (setup, plan) -> metrics dict, top-level (picklable)
    setup: Any  # contract.setup.Setup of the base scenario (every run flies over its world)
    plans: dict[str, Any]  # plan key -> planner.api.Plan
    timeout: float  # s of wall time per run
    classify: Callable[[dict], tuple[str, dict[str, Any]]]  # metrics -> (status, row values)

    def execute(self, task: RunTask) -> dict[str, Any]:
        """What a worker does with one task (``run_task``)."""
        return run_task(self, task)


@dataclass(frozen=True)
class RunTask:
    """One run: its index in the campaign, and the scenario it flies (without its world)."""

    index: int
    scenario: Any  # contract.scenario.Scenario, seed and disturbances of this run
    key: str  # the plan it flies (WorkerContext.plans)


def one_line(err: BaseException) -> str:
    """``Type: first line of the message``; a Ray task error names the error it wraps."""
    cause = getattr(err, "cause", None)
    if isinstance(cause, BaseException) and cause is not err:
        return one_line(cause)
    text = re.sub(r"\x1b\[[0-9;]*m", "", str(err)).strip().splitlines()
    return f"{type(err).__name__}: {text[0]}" if text else type(err).__name__


@contextlib.contextmanager
def soft_timeout(seconds: float) -> Iterator[None]:
    """Raise ``RunTimeout`` in the block after ``seconds`` of wall time (main thread only)."""
    if threading.current_thread() is not threading.main_thread() or not hasattr(
        signal, "setitimer"
    ):
        yield  # no signals here: the parent's deadline is the only limit
        return

    def expire(signum, frame):
        raise RunTimeout(f"ran past the timeout of {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


def run_task(context: WorkerContext, task: RunTask) -> dict[str, Any]:
    """Run one task; never raises: the outcome is ``{"status", "error", "values", "wall_s"}``."""
    t0 = time.perf_counter()
    try:
        setup = context.setup.with_scenario(task.scenario)
        with soft_timeout(context.timeout):
            metrics = context.run_fn(setup, context.plans[task.key])
        status, values = context.classify(metrics)
        return {"status": status, "error": "", "values": values, "wall_s": time.perf_counter() - t0}
    except RunTimeout as err:
        return failure("timeout", str(err), time.perf_counter() - t0)
    except Exception as err:
        return failure("error", one_line(err), time.perf_counter() - t0)


def failure(status: str, message: str, wall_s: float | None = None) -> dict[str, Any]:
    return {"status": status, "error": message, "values": {}, "wall_s": wall_s}


# ---- local: a multiprocessing pool --------------------------------------------------------------

_CONTEXT: WorkerContext | None = None


# One BLAS thread per worker process, as Ray gives its workers (unless the user chose otherwise):
# the runs are the parallelism, and idle BLAS threads spinning beside them cost CPU.
_WORKER_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _init_worker(blob: bytes) -> None:
    """Set the worker's environment, then unpickle the context (which imports numpy)."""
    global _CONTEXT
    for name, value in _WORKER_ENV.items():
        os.environ.setdefault(name, value)
    _CONTEXT = pickle.loads(blob)
    # Ctrl-C reaches the whole process group: the parent handles it and terminates the pool.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    mujoco_log_off()  # no MUJOCO_LOG.TXT in the user's folder


def _pool_entry(task: RunTask) -> dict[str, Any]:
    assert _CONTEXT is not None, "worker not initialised"
    return _CONTEXT.execute(task)


def default_workers() -> int:
    """The cores this process may use."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


def mp_context():
    """The ``multiprocessing`` context of the project's worker processes: forkserver where the
    platform has it (no fork of a process with threads), else spawn."""
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")


def start_forkserver(preload) -> None:
    """Start the local pool's forkserver now, importing the modules ``preload`` names before it
    forks any worker (``multiprocessing``'s ``set_forkserver_preload``; a forkserver already
    running keeps its own): called early, its imports overlap what the caller does before the
    pool starts. Nothing where there is no forkserver (the pool spawns)."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return
    from multiprocessing import forkserver

    if preload:
        multiprocessing.get_context("forkserver").set_forkserver_preload(list(preload))
    forkserver.ensure_running()


class LocalBackend:
    """A ``multiprocessing`` pool of ``workers`` processes (forkserver where available)."""

    name = "local"

    def __init__(self, context: WorkerContext, workers: int):
        self._mp = mp_context()
        # tasks a worker runs before a fresh one replaces it (None: never), a bound on what a
        # long-lived worker's native libraries keep (a suite's: harness.suite.worker.RECYCLE)
        self._recycle = getattr(context, "recycle", None)
        start_forkserver(getattr(context, "preload", ()))
        self._blob = pickle.dumps(context)
        self.slots = workers
        self._results: queue.SimpleQueue = queue.SimpleQueue()
        self._generation = 0
        self._pool = None
        self._tasks: dict[int, RunTask] = {}
        self._start()

    def _start(self) -> None:
        self._generation += 1
        self._tasks = {}
        self._pool = self._mp.Pool(self.slots, initializer=_init_worker, initargs=(self._blob,),
                                   maxtasksperchild=self._recycle)  # fmt: skip

    def submit(self, task: RunTask) -> None:
        generation, results = self._generation, self._results
        self._tasks[task.index] = task
        self._pool.apply_async(
            _pool_entry,
            (task,),
            callback=lambda outcome: results.put((generation, task.index, outcome)),
            error_callback=lambda err: results.put(
                (generation, task.index, failure("error", one_line(err)))
            ),
        )

    def wait(self, timeout: float) -> list[tuple[int, dict]]:
        try:
            items = [self._results.get(timeout=max(timeout, 0.0))]
        except queue.Empty:
            return []
        while not self._results.empty():
            items.append(self._results.get())
        done = []
        for generation, index, outcome in items:
            if generation == self._generation and self._tasks.pop(index, None) is not None:
                done.append((index, outcome))
        return done

    def abandon(self, indices: set[int]) -> list[RunTask]:
        """Kill the pool (the only way to stop a stuck worker); return the other runs lost."""
        lost = [t for i, t in self._tasks.items() if i not in indices]
        log.warning("campaign: runs %s did not answer; restarting the pool", sorted(indices))
        self._pool.terminate()
        self._pool.join()
        self._start()
        return lost

    def close(self) -> None:
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()
            self._pool = None


# ---- ray: one task per run ----------------------------------------------------------------------


def _ray_entry(context, task) -> dict[str, Any]:
    return context.execute(task)


def import_ray():
    try:
        import ray
    except ImportError:
        return None
    return ray


class RayBackend:
    """Ray tasks on an existing cluster (``address``) or on a local one started for the campaign."""

    name = "ray"

    def __init__(self, context: WorkerContext, workers: int | None, address: str | None):
        ray = import_ray()
        if ray is None:
            raise ImportError(RAY_MISSING)
        self._ray = ray
        self._owned = not ray.is_initialized()
        if self._owned:
            if address is None:
                ray.init(  # "local": a new instance, never a cluster found on this machine
                    address="local",
                    num_cpus=workers or default_workers(),
                    include_dashboard=False,
                    logging_level=logging.WARNING,
                    log_to_driver=False,
                )
            else:
                ray.init(address=address, logging_level=logging.WARNING, log_to_driver=False)
        self.slots = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
        # Runs are deterministic: a retry after a lost worker or node gives the same row.
        recycle = getattr(context, "recycle", None)  # Ray's max_calls: 0 is never
        self._remote = ray.remote(num_cpus=1, max_retries=2, max_calls=recycle or 0)(_ray_entry)
        self._context = ray.put(context)
        self._refs: dict[Any, int] = {}

    def submit(self, task: RunTask) -> None:
        self._refs[self._remote.remote(self._context, task)] = task.index

    def wait(self, timeout: float) -> list[tuple[int, dict]]:
        if not self._refs:
            return []
        refs = list(self._refs)
        ready, _ = self._ray.wait(refs, num_returns=1, timeout=max(timeout, 0.0))
        if ready:
            ready, _ = self._ray.wait(refs, num_returns=len(refs), timeout=0)
        done = []
        for ref in ready:
            index = self._refs.pop(ref)
            try:
                outcome = self._ray.get(ref)
            except Exception as err:  # the worker died, or the task could not run
                outcome = failure("error", one_line(err))
            done.append((index, outcome))
        return done

    def abandon(self, indices: set[int]) -> list[RunTask]:
        for ref, index in list(self._refs.items()):
            if index in indices:
                self._ray.cancel(ref, force=True)
                del self._refs[ref]
        return []

    def close(self) -> None:
        for ref in self._refs:
            self._ray.cancel(ref, force=True)
        self._refs = {}
        if self._owned:
            self._ray.shutdown()


# ---- the loop that drives either backend --------------------------------------------------------


def execute(context, todo: list, backend: str, workers, address, record) -> int:
    """Run ``todo`` (tasks with an ``index``) on ``backend`` ("local" or "ray"), keeping at most
    ``slots`` in flight; ``record(task, outcome)`` as each ends (a task that does not answer
    ``context.timeout`` + ``HARD_GRACE`` s after its start is recorded as a "timeout" failure and
    abandoned). Returns the slots used."""
    if backend == "local":
        runner = LocalBackend(context, min(workers or default_workers(), len(todo)))
    else:
        runner = RayBackend(context, workers, address)
    timeout = context.timeout
    pending = deque(todo)
    flying: dict[int, tuple[Any, float]] = {}  # index -> (task, deadline)
    try:
        while pending or flying:
            while pending and len(flying) < runner.slots:
                task = pending.popleft()
                runner.submit(task)
                flying[task.index] = (task, time.monotonic() + timeout + HARD_GRACE)
            next_deadline = min(deadline for _, deadline in flying.values())
            for index, outcome in runner.wait(min(next_deadline - time.monotonic(), 1.0)):
                task, _ = flying.pop(index)
                record(task, outcome)
            now = time.monotonic()
            expired = {i for i, (_, deadline) in flying.items() if deadline <= now}
            if expired:
                message = f"no answer {timeout + HARD_GRACE:g} s after the start; abandoned"
                for index in sorted(expired):
                    record(flying.pop(index)[0], failure("timeout", message))
                for task in reversed(runner.abandon(expired)):
                    del flying[task.index]
                    pending.appendleft(task)
        return runner.slots
    finally:
        runner.close()

"""The physics' limit of a suite's cells, for ``uavform bench`` (scripts/bench_suite.py).

``bare_times(out, rows, workers)``: for each cell (a leaderboard row of the suite in ``out``),
the wall seconds of the bare physics of the very flight it flew, ``mj_step`` and nothing else:
its plan flown again one control tick a call to record each tick's inputs
(``flight.bench.recorded_flight``, outside the timing), then those inputs replayed on the
flight's model from its first state with MuJoCo's C ``mj_step`` called from compiled code
(``flight.bench.replay_loop``, timed; its final state equals the flight's bit for bit), and the
hovering loop of the same model over the same seconds beside it (``flight.bench.bare_loop``).
Timed in ``workers`` processes at once, as the suite's cells ran, so that the reference shares
the machine the way the suite did.
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path


def _bare(folder: str) -> dict:
    from flight.bench import bare_loop, recorded_flight, replay_loop
    from harness.run_folder import RunFolder

    files = RunFolder(folder).read(metrics=False, airframe=True)
    s, plan, world = files.scenario, files.plan, files.setup.world
    replay = replay_loop(recorded_flight(s, plan, world))
    hover = bare_loop(s, float(files.flight.t[-1] - files.flight.t[0]), world)
    return {"replay": replay["wall"], "same": replay["same"], "hover": hover["wall"]}


def bare_times(out: Path, rows: list[dict], workers: int) -> list[dict]:
    """Each cell's {"replay", "same", "hover"} (s, bool, s), in the rows' order."""
    folders = [str(Path(out) / r["folder"]) for r in rows]
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    with ProcessPoolExecutor(workers, mp_context=context) as pool:
        list(pool.map(_bare, folders[:workers]))  # the workers started and warm
        return list(pool.map(_bare, folders))

"""The physics' limit of a suite's cells, for ``uavform bench`` (scripts/bench_suite.py).

``bare_times(cells, workers)``: for each cell (its ``cell.json`` record), the wall seconds of the
bare ``mj_step(m, d)`` loop over the cell's flown seconds on the model its flight flew
(``flight.bench.bare_loop``: the scene built outside the timing, the UAVs hovering), timed in
``workers`` processes at once, as the suite's cells ran, so that the reference shares the
machine the way the suite did.
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor


def _bare(job: tuple[str, list[float]]) -> list[float]:
    from flight.bench import bare_loop
    from harness.setup import load_setup

    path, flown = job
    setup = load_setup(path)
    return [bare_loop(setup.scenario, seconds, setup.world)["wall"] for seconds in flown]


def bare_times(cells: list[dict], workers: int) -> list[float]:
    """The bare mj_step wall seconds of each cell, in the cells' order."""
    by_file: dict[str, list[int]] = {}
    for i, c in enumerate(cells):
        by_file.setdefault(c["scenario_file"], []).append(i)
    jobs = [(f, [cells[i]["flown_s"] for i in idx]) for f, idx in by_file.items()]
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    with ProcessPoolExecutor(workers, mp_context=context) as pool:
        list(pool.map(_bare, [(jobs[0][0], [1.0])] * workers))  # workers started and warm
        times = list(pool.map(_bare, jobs))
    out = [0.0] * len(cells)
    for (_, idx), walls in zip(by_file.items(), times, strict=True):
        for i, w in zip(idx, walls, strict=True):
            out[i] = w
    return out

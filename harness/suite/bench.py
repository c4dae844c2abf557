"""The physics' limit of a suite's cells, for ``uavform bench`` (scripts/bench_suite.py).

``Replays(workers)``: ``times(out, rows)`` gives, for each cell (a leaderboard row of the suite
in ``out``), the wall seconds of the bare physics of the very flight it flew, ``mj_step`` and
nothing else: its plan flown again one control tick a call to record each tick's inputs
(``flight.bench.recorded_flight``, outside the timing), then those inputs replayed on the
flight's model from its first state with MuJoCo's C ``mj_step`` called from compiled code
(``flight.bench.replay_loop``, timed; its final state equals the recording's bit for bit), and,
with ``hover``, the hovering loop of the same model over the same seconds beside it
(``flight.bench.bare_loop``).

The cells are timed in ``workers`` processes at once, as the suite's cells ran, so that the
reference shares the machine the way the suite did. Each process keeps the recordings of the
cells it was given (a cell always goes to the same process, the longest first to the least
loaded): a suite flown again (its cells are deterministic: the same flights) is replayed
without recording it again, so a benchmark can alternate suite and reference rounds.
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

_RECORDS: dict[str, dict] = {}  # in a replay process: the cell's folder name -> its recording


def _bare(folder: str, name: str, hover: bool) -> dict:
    from flight.bench import bare_loop, recorded_flight, replay_loop
    from harness.run_folder import RunFolder

    files = None
    if name not in _RECORDS:
        files = RunFolder(folder).read(metrics=False, airframe=True)
        _RECORDS[name] = recorded_flight(files.scenario, files.plan, files.setup.world)
    replay = replay_loop(_RECORDS[name])
    times = {"replay": replay["wall"], "same": replay["same"], "hover": None}
    if hover:
        files = files or RunFolder(folder).read(metrics=False, airframe=True)
        seconds = float(files.flight.t[-1] - files.flight.t[0])
        times["hover"] = bare_loop(files.scenario, seconds, files.setup.world)["wall"]
    return times


class Replays:
    """``workers`` replay processes (module doc); a context manager that closes them."""

    def __init__(self, workers: int):
        from harness.campaign.backends import mp_context

        self._pools = [ProcessPoolExecutor(1, mp_context=mp_context()) for _ in range(workers)]
        self._owner: dict[str, int] = {}  # a cell's folder name -> the process that keeps it
        self._load = [0.0] * workers  # simulated seconds given to each process

    def times(self, out: Path, rows: list[dict], *, hover: bool = False) -> list[dict]:
        """Each row's cell's {"replay": s, "same": bool, "hover": s or None}, in the rows' order."""
        for r in sorted(rows, key=lambda r: -float(r["flown_s"])):
            if r["folder"] not in self._owner:
                least = min(range(len(self._pools)), key=self._load.__getitem__)
                self._owner[r["folder"]] = least
                self._load[least] += float(r["flown_s"])
        futures = [
            self._pools[self._owner[r["folder"]]].submit(
                _bare, str(Path(out) / r["folder"]), r["folder"], hover
            )
            for r in rows
        ]
        return [f.result() for f in futures]

    def close(self) -> None:
        for pool in self._pools:
            pool.shutdown(cancel_futures=True)

    def __enter__(self) -> Replays:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

"""``uavform suite MISSIONS... --planner A [--planner B ...] [--controller C ...] [--runs N]
[--backend local|ray] [--workers W] [--address ADDR] --out DIR`` (docs/suite.md).

One progress line for the suite (cells done, failures so far, time left), and at the end the
leaderboard's top lines. Exit 0 when every cell held every bound, 1 when some did not (the rows
are written either way), 2 for bad input (nothing written).
"""

from __future__ import annotations

import sys
from pathlib import Path

from .cli_guard import count

EXIT_OK, EXIT_FAILED = 0, 1
RUNS_MAX = 10**6
WORKERS_MAX = 1024


def add_parser(sub):
    s = sub.add_parser(
        "suite",
        help="missions x planners x controllers flown and scored: leaderboard.csv/.md/.png",
    )
    s.add_argument("missions", nargs="+", metavar="MISSION",
                   help="scenario files, folders of them, or gen:KIND:SEEDS "
                   "(e.g. gen:gates:1000-1049, gen:all:1000-1016)")  # fmt: skip
    s.add_argument("--planner", action="append", default=[],
                   help="a planner (repeatable): paper, uavform, virtual_structure, "
                   "consensus_cbf, an entry point, module:function, file.py:function")  # fmt: skip
    s.add_argument("--controller", action="append", default=[],
                   help="a controller (repeatable; default: each scenario's own)")  # fmt: skip
    s.add_argument("--runs", type=count(1, RUNS_MAX), default=1,
                   help="flights per cell; more than 1: [campaign] perturbed, as a campaign's")  # fmt: skip
    s.add_argument("--backend", choices=("local", "ray"), default="local")
    s.add_argument("--workers", type=count(1, WORKERS_MAX),
                   help="missions at once (default: the cores this process may use)")  # fmt: skip
    s.add_argument(
        "--address", help="--backend ray: a cluster's address (default: a new local one)"
    )
    s.add_argument("--no-figures", action="store_true", help="leave out leaderboard.png and "
                   "the worst cells' figures")  # fmt: skip
    s.add_argument("--out", type=Path, required=True,
                   help="the suite's folder: new, empty, or this same suite's (resumed)")  # fmt: skip
    return s


def run(args, bars) -> int:
    if args.backend == "local":  # the workers' forkserver imports while this process does
        from .campaign.backends import start_forkserver
        from .suite.worker import PRELOAD

        start_forkserver(PRELOAD)
    from .suite import run_suite
    from .suite.leaderboard import summary_lines

    line = SuiteLine(enabled=bars.enabled, tty=bars.tty)
    try:
        result = run_suite(
            args.missions, args.planner, out=args.out, controllers=args.controller,
            runs=args.runs, backend=args.backend, workers=args.workers, address=args.address,
            progress=line, figures=not args.no_figures,
        )  # fmt: skip
    finally:
        line.close()
    for text in summary_lines(result.rows):
        print(text)
    done = f"{result.ran} cells run, {len(result.rows) - result.ran} read back"
    print(f"wrote {result.out} ({done}; {result.wall_s:.1f} s on {result.workers} workers)")
    return EXIT_OK if result.passed else EXIT_FAILED


class SuiteLine:
    """The suite's one progress line: a tqdm bar on a terminal, else a line every 10 %."""

    def __init__(self, *, enabled: bool, tty: bool, stream=None):
        self.enabled, self.tty = enabled, tty
        self.stream = stream if stream is not None else sys.stderr
        self.bar = None
        self.decile = -1

    def __call__(self, p) -> None:
        if not self.enabled:
            return
        left = "?" if p.left is None else _duration(p.left)
        facts = f"{p.failed} failed, about {left} left"
        if self.tty:
            if self.bar is None:
                from tqdm import tqdm

                self.bar = tqdm(total=p.total, initial=0, desc="suite", unit="cell",
                                file=self.stream, leave=True)  # fmt: skip
            self.bar.update(p.done - self.bar.n)
            self.bar.set_postfix_str(facts)
            return
        decile = int(10 * p.done / max(p.total, 1) + 1e-9)
        if decile > self.decile or p.done == p.total:
            self.decile = decile
            print(f"uavform: suite: {p.done}/{p.total} cells, {facts} "
                  f"({_duration(p.elapsed)} elapsed)", file=self.stream, flush=True)  # fmt: skip

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def _duration(seconds: float) -> str:
    seconds = max(0.0, float(seconds))
    if seconds < 60:
        return f"{seconds:.0f} s"
    minutes, s = divmod(round(seconds), 60)
    return (
        f"{minutes} min {s:02d} s" if minutes < 60 else f"{minutes // 60} h {minutes % 60:02d} min"
    )

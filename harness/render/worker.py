"""A video worker process of ``harness.render.segments``: renders one block of frames.

    python -m harness.render.worker JOB J0 J1 SEGMENT

JOB: the pickled job of ``harness.render.video.render_video``; frames J0..J1-1 go to the MP4
SEGMENT. The frame count is printed after each frame (the parent's progress); an error is one
line on standard error and exit code 1.
"""

from __future__ import annotations

import os
import pickle
import sys
from pathlib import Path


class Orphaned(RuntimeError):
    """The parent is gone (killed without its cleanup): the worker stops rather than render
    for nobody."""


class _Printer:
    """The worker's counter: prints its frame count (read by the parent,
    ``harness.render.segments``), and stops the worker once its parent is gone."""

    def __init__(self) -> None:
        self.value = 0
        self._parent = os.getppid()

    def add(self) -> None:
        if os.getppid() != self._parent:
            raise Orphaned("the parent process is gone")
        self.value += 1
        print(self.value, flush=True)


def _main(argv: list[str]) -> int:
    job_file, j0, j1, segment = argv[0], int(argv[1]), int(argv[2]), Path(argv[3])
    from harness.render.video import render_block

    job = pickle.loads(Path(job_file).read_bytes())
    try:
        render_block(job, j0, j1, segment, counter=_Printer())
    except Orphaned:
        Path(segment).unlink(missing_ok=True)
        return 1
    except Exception as err:  # one line for the parent's message
        print(f"{type(err).__name__}: {' '.join(str(err).split())}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":  # python -m harness.render.worker JOB J0 J1 SEGMENT
    sys.exit(_main(sys.argv[1:]))

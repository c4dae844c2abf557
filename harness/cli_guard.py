"""The CLI's guards: one-line refusals, signals, and the checks that come before any work.

- ``error_line(err, known)``: every exception as the one line ``uavform: error: ...`` (a
  ``ScenarioError``'s ``FILE: KEY: problem``; an ``OSError``'s file and reason; MuJoCo's and
  anyone's multi-line text folded onto one line); the traceback only with ``--debug``.
- ``signals_as_interrupts()``: SIGTERM and SIGHUP raise ``Terminated`` (a ``KeyboardInterrupt``)
  like Ctrl-C, so every ``finally`` runs and no partial file is left; exit 128 + the signal, and
  ``interrupt_exit``'s one line naming the signal, the stage and what the run folder lacks.
- ``finite_float``, ``positive_float``, ``count``, ``video_size``: argparse ``type=`` functions,
  so that every number on the command line is finite and within its stated range, or refused
  by argparse in one line, exit 2, before anything runs.
- ``check_out_file``, ``check_campaign_folder``, ``check_video``: an output path or option refused
  before the work that would fail on it.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import math
import os
import re
import signal
import sys
import tempfile
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from contract.errors import ScenarioError

__all__ = [
    "OneLineParser",
    "Terminated",
    "check_campaign_folder",
    "check_out_file",
    "check_video",
    "count",
    "error_line",
    "finite_float",
    "interrupt_exit",
    "positive_float",
    "signals_as_interrupts",
    "video_size",
]

SIGNALS = tuple(
    s
    for s in (signal.SIGINT, getattr(signal, "SIGTERM", None), getattr(signal, "SIGHUP", None))
    if s is not None
)


def one_line(text: str) -> str:
    """``text`` with every run of whitespace (newlines included) as one space."""
    return " ".join(str(text).split())


def _final_name(path: Any) -> str:
    """The name a file of ``contract.atomic`` is written under, for its temporary name."""
    text = str(path)
    m = re.fullmatch(r"(?P<dir>.*/)?\.(?P<name>.+)\.[^./]+\.part(\.[^./]+)?", text)
    return f"{m['dir'] or ''}{m['name']}" if m else text


class Terminated(KeyboardInterrupt):
    """SIGINT, SIGTERM or SIGHUP, delivered as an interrupt."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


@contextlib.contextmanager
def signals_as_interrupts() -> Iterator[None]:
    """Within the block, SIGINT, SIGTERM and SIGHUP raise ``Terminated`` (once: any second one
    is ignored while the cleanup and the run folder's marker are written). A signal ignored
    when the block starts (SIGINT of a background job) stays ignored. Outside the main thread,
    nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        for s in SIGNALS:
            signal.signal(s, signal.SIG_IGN)
        raise Terminated(signum)

    caught = [s for s in SIGNALS if signal.getsignal(s) is not signal.SIG_IGN]
    old = {s: signal.signal(s, handler) for s in caught}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def interrupt_exit(err: KeyboardInterrupt) -> tuple[int, str]:
    """The exit code, 130 (SIGINT), 143 (SIGTERM) or 129 (SIGHUP), and the one line: the
    signal, the stage it stopped (``err.stage``, ``harness.pipeline.stage``) and, for a run
    folder (``err.folder``, ``harness.pipeline.marking``), what it lacks and how to finish it."""
    signum = getattr(err, "signum", signal.SIGINT)
    head = f"uavform: interrupted ({signal.Signals(signum).name})"
    stage = getattr(err, "stage", None)
    if stage is not None:
        head += f" during {stage}"
    folder = getattr(err, "folder", None)
    if folder is None:
        told = "nothing was written" if stage == "setup" else "finished files are kept"
        return 128 + signum, f"{head}; {told}, no partial file was left"
    from .run_folder import RunFolder

    missing = ", ".join(getattr(err, "missing", ()))
    tail = f"{folder} keeps the finished files; missing: {missing} ({RunFolder.INTERRUPTED})"
    if not missing:  # stopped after its last file, or a render again: the earlier files stand
        tail = f"{folder}: no file is missing ({RunFolder.INTERRUPTED})"
    elif getattr(err, "renderable", False):
        tail += f"; uavform render {folder} finishes it"
    return 128 + signum, f"{head}; {tail}"


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value


def finite_float(lo: float, hi: float, unit: str = "", *, above: bool = False) -> Callable:
    """An argparse ``type=``: a finite number from ``lo`` (above it, with ``above``) to ``hi``."""

    def parse(text: str) -> float:
        value = _number(text)
        if value > hi or value < lo or (above and value == lo):
            low = f"above {lo:g}" if above else f"at least {lo:g}"
            raise argparse.ArgumentTypeError(f"must be {low} and at most {hi:g}{unit}, got {text}")
        return value

    return parse


def positive_float(hi: float, unit: str = "") -> Callable:
    """An argparse ``type=``: a finite number above 0, at most ``hi``."""
    return finite_float(0.0, hi, unit, above=True)


def count(lo: int, hi: int) -> Callable:
    """An argparse ``type=``: a whole number from ``lo`` to ``hi``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"must be from {lo} to {hi}, got {value}")
        return value

    return parse


SIDE_MAX = 16384  # px, the largest side of a video frame (OpenGL's usual framebuffer limit)


def video_size(text: str) -> tuple[int, int]:
    """An argparse ``type=``: ``WxH``, each even, from 16 to ``SIDE_MAX`` pixels."""
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WxH such as 1280x720, got {text!r}") from None
    if not (16 <= width <= SIDE_MAX and 16 <= height <= SIDE_MAX) or width % 2 or height % 2:
        raise argparse.ArgumentTypeError(
            f"width and height must be even and from 16 to {SIDE_MAX}, got {text}"
        )
    return width, height


def error_line(err: BaseException, known: tuple[type[BaseException], ...]) -> str:
    """The one line an exception gives the user (see the module's text)."""
    if isinstance(err, known):
        text = str(err) or type(err).__name__
    elif isinstance(err, OSError):
        reason = err.strerror or os.strerror(err.errno) if err.errno else str(err)
        if err.errno == errno.ENOSPC:
            reason = "no space left on the device"
        parts = [_final_name(p) for p in (err.filename, err.filename2) if p is not None]
        text = ": ".join([*(str(p) for p in parts[:1]), reason or type(err).__name__])
    elif isinstance(err, MemoryError):
        text = (
            "out of memory: the job needs more than this machine has "
            "(docs/inputs.md, [caps]: keeps the estimate within bounds)"
        )
    elif isinstance(err, RecursionError):
        text = "the input is nested too deeply"
    else:
        detail = one_line(str(err))[:300]
        text = f"internal error ({type(err).__name__}{': ' + detail if detail else ''}); " + (
            "rerun with --debug for the traceback"
        )
    return f"uavform: error: {one_line(text)}"


class OneLineParser(argparse.ArgumentParser):
    """argparse, with its usage errors on one line (``uavform: error: ...``), exit 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        print(
            f"uavform: error: {one_line(message)} (see uavform {self._sub()}--help)",
            file=sys.stderr,
        )
        raise SystemExit(2)

    def _sub(self) -> str:
        parts = self.prog.split()[1:]
        return (" ".join(parts) + " ") if parts else ""


def check_out_file(path: Path) -> None:
    """``bench --out FILE``: a file that can be written, checked before the benchmark runs."""
    path = Path(path)
    file = str(path)
    if path.is_dir():
        raise ScenarioError("is a folder; give a file name", file=file, key="--out")
    parent = path.parent
    if not parent.is_dir():
        raise ScenarioError(f"no such folder {str(parent)!r}", file=file, key="--out")
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".probe", dir=parent)
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        raise ScenarioError(
            f"cannot write there: {err.strerror or err}", file=file, key="--out"
        ) from None


def check_campaign_folder(out: Path) -> None:
    """``campaign --resume --out DIR``: DIR is missing, empty or a campaign's folder."""
    out = Path(out)
    if not out.exists():
        return
    if not out.is_dir():
        raise ScenarioError("is not a folder; --resume refused", file=str(out), key="--out")
    from .campaign.runner import FILES as CAMPAIGN_FILES
    from .run_folder import RunFolder

    names = {p.name for p in out.iterdir() if not p.name.startswith(".")}
    run = sorted(names & {*RunFolder.RUN_FILES, RunFolder.REPORT} - {RunFolder.SCENARIO})
    if run:
        raise ScenarioError(
            f"holds a uavform run ({run[0]}), not a campaign; --resume refused",
            file=str(out),
            key="--out",
        )
    if names and not names & set(CAMPAIGN_FILES):
        raise ScenarioError(
            "is not a campaign folder (no runs.csv); --resume refused", file=str(out), key="--out"
        )
    if RunFolder.SCENARIO in names:
        import json

        from contract.scenario import MAX_SCENARIO_BYTES, read_regular_file

        path = out / RunFolder.SCENARIO
        raw = read_regular_file(path, max_bytes=MAX_SCENARIO_BYTES, file=str(path))
        try:
            json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, ValueError, RecursionError):
            raise ScenarioError(
                f"not valid JSON: not a campaign's {path.name}; --resume refused", file=str(path)
            ) from None


def check_video(options: Any, scenario: Any, args: Any) -> None:
    """The video options against the scenario's ``[caps]`` (frames, pixels)."""
    if getattr(args, "no_video", False):
        return
    from contract.caps import check_frames

    from .render.video import DEFAULT_FPS, DEFAULT_HEIGHT, DEFAULT_WIDTH

    fps = options.fps or DEFAULT_FPS
    width, height = options.width or DEFAULT_WIDTH, options.height or DEFAULT_HEIGHT
    try:
        check_frames(scenario.caps, options.seconds, fps, width, height)
    except ScenarioError as err:
        raise err.with_file(str(scenario.source)) from None

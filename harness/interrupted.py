"""A run folder's record of an interrupted command: ``interrupted.json`` (``RunFolder.INTERRUPTED``).

A command that writes into a run folder runs its stages inside ``harness.pipeline.marking``. When
a signal stops it (Ctrl-C, SIGTERM or SIGHUP, each an interrupt: ``harness.cli_guard``), ``mark``
writes the marker, atomically::

    {"signal": "SIGTERM", "stage": "video", "time": "2025-01-31T12:00:00+00:00",
     "missing": ["flight.mp4", "report.md"], "command": ["figures", "views", "video", "report"]}

``missing``: the outputs of the stage it stopped in and of every later stage of the command that
the folder lacks, the stage's own folder (``figures/``, filled file by file) counted missing
whatever it holds. Every other file is complete (``contract.atomic``). A ``report.md`` already
there (an earlier run's) gets a closing section naming what is missing (``note_report``).

A later command that finishes without interruption settles the marker (``settle``): it drops
what that command wrote and what now exists, and removes the file once nothing is missing; so
``uavform render RUN`` finishes a run stopped in its figures, views, video or report.
"""

from __future__ import annotations

import datetime as _dt
import signal
from collections.abc import Sequence
from typing import Any

from contract.atomic import save_json, save_text

from .run_folder import RunFolder

__all__ = [
    "mark",
    "missing_from",
    "note_lines",
    "read_marker",
    "renderable",
    "settle",
    "signal_name",
]

NOTE_HEADING = "## Interrupted"
# what ``uavform render`` writes: a marker missing only these is finished by it
RENDERED = (RunFolder.FIGURES, RunFolder.VIDEO, RunFolder.REPORT)


def signal_name(err: BaseException) -> str:
    """SIGINT for Ctrl-C, else the name of the signal an interrupt carries (``Terminated``)."""
    return signal.Signals(getattr(err, "signum", signal.SIGINT)).name


def missing_from(
    folder: RunFolder, stage: str | None, stages: Sequence[str]
) -> tuple[str, list[str]]:
    """(the stage, the outputs missing) for a command of ``stages`` stopped in ``stage`` (None:
    between two stages, so the first whose outputs the folder lacks)."""
    files = RunFolder.STAGE_FILES
    if stage not in stages:
        lacking = [s for s in stages if not all(folder.has(n) for n in files.get(s, ()))]
        stage = lacking[0] if lacking else stages[-1]
    missing: list[str] = []
    for i, later in enumerate(stages[stages.index(stage) :]):
        for name in files.get(later, ()):
            partial = i == 0 and name == RunFolder.FIGURES  # a folder is filled file by file
            if (partial or not folder.has(name)) and name not in missing:
                missing.append(name)
    return stage, missing


def mark(folder: RunFolder, err: BaseException, stages: Sequence[str]) -> dict[str, Any]:
    """Write ``interrupted.json`` for the interrupt ``err`` (its ``stage`` when a stage set it);
    return the marker."""
    stage, missing = missing_from(folder, getattr(err, "stage", None), stages)
    marker = {
        "signal": signal_name(err),
        "stage": stage,
        "time": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "missing": missing,
        "command": list(stages),
    }
    save_json(folder / folder.INTERRUPTED, marker)
    note_report(folder, marker)
    return marker


def read_marker(folder: RunFolder) -> dict[str, Any] | None:
    """The marker of ``folder``, None when it has none (``RunFolder.interruption``)."""
    return folder.interruption()


def renderable(folder: RunFolder, marker: dict[str, Any]) -> bool:
    """Whether ``uavform render`` finishes it: the flight and its scores are there, and only
    render's outputs are missing."""
    have = all(folder.has(n) for n in RunFolder.RUN_FILES)
    return have and all(n in RENDERED for n in marker["missing"])


def settle(folder: RunFolder, stages: Sequence[str]) -> list[str]:
    """After a command of ``stages`` finished: the marker's outputs still missing (none: the
    marker is removed; some: it is rewritten and ``report.md`` says so)."""
    marker = read_marker(folder)
    if marker is None:
        return []
    made = {n for s in stages for n in RunFolder.STAGE_FILES.get(s, ())}
    left = [
        n
        for n in marker["missing"]
        if n not in made and not (folder.has(n) and n != RunFolder.FIGURES)
    ]
    if not left:
        (folder / folder.INTERRUPTED).unlink(missing_ok=True)
        return []
    marker["missing"] = left
    save_json(folder / folder.INTERRUPTED, marker)
    note_report(folder, marker)
    return left


def note_lines(folder: RunFolder, marker: dict[str, Any] | None) -> list[str]:
    """The report's closing section for ``marker`` (none for None or nothing missing)."""
    if not marker or not marker.get("missing"):
        return []
    finish = (
        f" `uavform render {folder.path}` finishes it."
        if renderable(folder, marker)
        else " Run it again into a new folder to have them."
    )
    return [
        "",
        NOTE_HEADING,
        "",
        f"This run was stopped by {marker.get('signal')} during {marker.get('stage')} "
        f"({marker.get('time')}): {', '.join(marker['missing'])} "
        f"{'is' if len(marker['missing']) == 1 else 'are'} missing or incomplete "
        f"({RunFolder.INTERRUPTED}).{finish}",
    ]


def note_report(folder: RunFolder, marker: dict[str, Any]) -> None:
    """``report.md``, when there is one, ending with the note of ``marker`` (any earlier note
    replaced)."""
    if not folder.has(folder.REPORT):
        return
    text = (folder / folder.REPORT).read_text()
    text = text.split(f"\n{NOTE_HEADING}\n")[0].rstrip("\n")
    save_text(folder / folder.REPORT, "\n".join([text, *note_lines(folder, marker)]) + "\n")

"""The run folder: one type owns its layout, its claim, its atomic writes and its checked read.

A run folder holds one scenario's files::

    scenario.json   the scenario, every default filled in
    terrain.npz     the surface grid flown over (x, y, z)
    plan.npz        the plan (planner.api.Plan), its digest naming the scenario it is for
    flight.npz      the flight flown from that plan (flight.record.Flight)
    metrics.json    the scores (scoring), recomputed from the files above alone
    report.md       the report, figures/ its figures, flight.mp4 its video
    interrupted.json  only while a command writing here was interrupted (below)

Each name is written once, here (``RunFolder.PLAN`` ...). ``RunFolder.fresh(name)`` claims a new
``runs/<name>-<UTC time>`` (``-2``, ``-3`` ... if taken; ``<name>`` made safe by
``folder_name``: no ``/``, no ``..``, no hidden or control characters, at most ``NAME_MAX``
characters); ``RunFolder.claim(out, files, whole=...)`` an explicit ``--out``: for a whole run
it must not exist or be empty, for a stage only ``files`` must be absent. Claiming is atomic: a
new folder by the ``mkdir`` that creates it (of two runs started together, one gets
``FileExistsError``), an existing empty one by creating the marker folder ``CLAIM`` inside it,
never by checking first and creating after. Every file is written atomically
(``contract.atomic``): an interrupted run leaves only finished files under final names.

A command stopped by a signal (``harness.pipeline.marking``) leaves ``interrupted.json``: the
signal, the stage it stopped in, the UTC time and the outputs it did not finish
(``mark_interrupted``; an earlier ``report.md`` gets a closing section saying so). A later
command that writes what was missing here prunes the list and, once nothing is missing, removes
the file (``settle_interrupted``): ``uavform render`` finishes a run stopped in its outputs.

``read()`` is the one checked read of a finished run (render, export, view, recompute): the
files present, of the right kind, and belonging together (``harness.run_files``).
"""

from __future__ import annotations

import datetime as _dt
import os
import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from contract.atomic import save_json, save_npz
from contract.errors import ScenarioError

__all__ = ["NAME_MAX", "RunDirError", "RunFiles", "RunFolder", "folder_name"]

NAME_MAX = 64  # characters of the scenario's name kept in a run folder's name
_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")


class RunDirError(RuntimeError):
    """The output folder would overwrite an earlier run's files."""


def folder_name(name: str) -> str:
    """``name`` as one safe path component: runs of other characters become ``-``, no leading
    ``.`` or ``-`` (no hidden folder, no ``..``), at most ``NAME_MAX`` characters; never empty."""
    safe = _UNSAFE.sub("-", name).lstrip(".-")[:NAME_MAX].rstrip(".-")
    return safe or "scenario"


@dataclass(frozen=True)
class RunFiles:
    """A finished run read back and checked (``RunFolder.read``)."""

    folder: Path
    setup: Any  # contract.setup.Setup of scenario.json
    plan: Any  # planner.api.Plan
    flight: Any  # flight.record.Flight
    metrics: dict[str, Any] | None  # metrics.json (None when it was not asked for)

    @property
    def scenario(self) -> Any:
        return self.setup.scenario


class RunFolder:
    """The layout of one run folder (see the module's text)."""

    SCENARIO = "scenario.json"
    TERRAIN = "terrain.npz"
    PLAN = "plan.npz"
    FLIGHT = "flight.npz"
    METRICS = "metrics.json"
    REPORT = "report.md"
    VIDEO = "flight.mp4"
    FIGURES = "figures"
    EXPORT = "export"
    CLAIM = ".uavform-claim"  # the marker that claims an existing empty --out for one run
    INTERRUPTED = "interrupted.json"  # a command writing here was stopped by a signal
    WORLD_FILES = (SCENARIO, TERRAIN)
    PLAN_FILES = (PLAN,)
    FLIGHT_FILES = (FLIGHT, METRICS)
    RUN_FILES = (*WORLD_FILES, *PLAN_FILES, *FLIGHT_FILES)
    # what each stage of harness.pipeline (STAGES) writes here
    STAGE_FILES: ClassVar[dict[str, tuple[str, ...]]] = {
        "world": WORLD_FILES,
        "plan": PLAN_FILES,
        "fly": (FLIGHT,),
        "score": (METRICS,),
        "figures": (FIGURES,),
        "views": (FIGURES,),
        "video": (VIDEO,),
        "report": (REPORT,),
    }

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)

    def __truediv__(self, name: str) -> Path:
        return self.path / name

    def __fspath__(self) -> str:
        return os.fspath(self.path)

    def __repr__(self) -> str:
        return f"RunFolder({str(self.path)!r})"

    def has(self, name: str) -> bool:
        return (self.path / name).exists()

    @classmethod
    def fresh(cls, name: str, root: str | Path = "runs") -> RunFolder:
        """A new folder ``root/<safe name>-<UTC time>`` that did not exist (created)."""
        root = Path(root)
        stamp = _dt.datetime.now(_dt.UTC).strftime("%Y%m%d-%H%M%S")
        base = root / f"{folder_name(name)}-{stamp}"
        candidate, n = base, 1
        while True:
            try:
                candidate.mkdir(parents=True, exist_ok=False)
                return cls(candidate)
            except FileExistsError:
                n += 1
                candidate = base.with_name(f"{base.name}-{n}")
            except OSError as err:
                raise RunDirError(f"{root}: cannot create a run folder: {err.strerror}") from None

    @classmethod
    def claim(cls, out: str | Path, files: Iterable[str] = (), *, whole: bool) -> RunFolder:
        """Create or accept ``out`` for writing ``files``; raise ``RunDirError`` if it would
        overwrite. whole: a whole run (``out`` missing or empty, claimed atomically); else a
        stage adding ``files`` to an earlier stage's folder (only they must be absent)."""
        out = Path(out)
        above = next((p for p in out.parents if p.exists() or p.is_symlink()), None)
        if above is not None and not above.is_dir():
            raise RunDirError(f"{out}: {above} is a file, not a folder")
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
            try:
                out.mkdir()
                return cls(out)  # ours: created by this mkdir
            except FileExistsError:
                pass
            if not out.is_dir():
                raise RunDirError(f"{out}: exists and is not a folder")
            if whole:
                _claim_empty(out, cls.CLAIM)
            else:
                _check_absent(out, files)
        except OSError as err:
            raise RunDirError(
                f"{out}: cannot use it as the output folder: {err.strerror}"
            ) from None
        return cls(out)

    # -- writes (each atomic) --------------------------------------------------------------
    def write_world(self, setup: Any) -> None:
        """``scenario.json`` (every default filled in) and ``terrain.npz`` (the surface grid)."""
        from contract.scenario import scenario_to_dict

        save_json(self / self.SCENARIO, scenario_to_dict(setup.scenario))
        surface = setup.world.surface
        save_npz(self / self.TERRAIN, x=surface.x, y=surface.y, z=surface.z)

    def write_plan(self, plan: Any) -> None:
        plan.save(self / self.PLAN)

    def write_flight(self, flight: Any) -> None:
        flight.save(self / self.FLIGHT)

    def write_metrics(self, metrics: dict[str, Any]) -> None:
        save_json(self / self.METRICS, metrics)

    # -- reads -----------------------------------------------------------------------------
    def check_holds(self, scenario: Any) -> None:
        """Refuse adding files here when ``scenario.json`` is another scenario's."""
        from .run_files import check_same_scenario

        if self.has(self.SCENARIO):
            check_same_scenario(self / self.SCENARIO, scenario)

    def read(self, *, metrics: bool = True, airframe: bool = False) -> RunFiles:
        """The finished run here, checked: its files present and regular, of their kind, and
        of one run (the plan's digest names the scenario; the flight has the plan's UAVs and
        time span). metrics: read ``metrics.json`` too; airframe: check the quadrotor model
        (for what builds the MuJoCo scene)."""
        from .run_files import load_flight, load_metrics, load_run_plan
        from .setup import load_setup

        if not self.path.exists():
            raise ScenarioError("not a run folder (no such folder)", file=str(self.path))
        if not self.path.is_dir():
            raise ScenarioError("not a run folder (a file, not a folder)", file=str(self.path))
        need = [self.SCENARIO, self.PLAN, self.FLIGHT] + ([self.METRICS] if metrics else [])
        missing = [f for f in need if not self.has(f)]
        if missing:
            raise ScenarioError(
                f"not a finished run (missing {', '.join(missing)}{self._stopped()})",
                file=str(self.path),
            )
        setup = load_setup(self / self.SCENARIO, airframe=airframe)
        plan = load_run_plan(self / self.PLAN, setup.scenario)
        flight = load_flight(self / self.FLIGHT, setup.scenario, plan)
        scores = load_metrics(self / self.METRICS) if metrics else None
        return RunFiles(folder=self.path, setup=setup, plan=plan, flight=flight, metrics=scores)

    def interruption(self) -> dict[str, Any] | None:
        """``interrupted.json`` (``harness.interrupted``), None when there is none (or none
        that can be read)."""
        import json

        try:
            marker = json.loads((self / self.INTERRUPTED).read_text())
        except (OSError, UnicodeDecodeError, ValueError, RecursionError):
            return None
        ok = isinstance(marker, dict) and isinstance(marker.get("missing"), list)
        return marker if ok else None

    def _stopped(self) -> str:
        """What a marker says, for ``read``'s refusal: "; stopped by SIGTERM during fly
        (interrupted.json)"; "" without one."""
        marker = self.interruption()
        if marker is None:
            return ""
        return (
            f"; stopped by {marker.get('signal')} during {marker.get('stage')} ({self.INTERRUPTED})"
        )


def _claim_empty(out: Path, marker: str) -> None:
    if any(out.iterdir()):
        raise RunDirError(
            f"{out}: already holds an earlier run; choose another --out "
            "(or leave it out for a fresh folder)"
        )
    try:
        (out / marker).mkdir()
    except FileExistsError:
        raise RunDirError(f"{out}: claimed by another uavform run") from None


def _check_absent(out: Path, files: Iterable[str]) -> None:
    clash = [f for f in files if (out / f).exists()]
    if clash:
        raise RunDirError(
            f"{out}: already holds {clash[0]}; refusing to overwrite it (choose another --out)"
        )
    if not os.access(out, os.W_OK | os.X_OK):
        raise RunDirError(f"{out}: cannot write there: permission denied")

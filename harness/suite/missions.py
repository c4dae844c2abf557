"""A suite's missions: scenario files, folders of them, and generator specs, expanded in order.

``expand(specs)`` turns the command line's MISSIONS into ``SuiteMission``s, before anything is
written: a file is itself (``*.toml`` or a run's ``scenario.json``), a folder is its ``*.toml``
files in name order (a folder with none is refused), and ``gen:KIND:SEEDS`` is drawn
(``harness.missions.generate``, deterministic per kind and seed) into missions kept in memory
until ``write_generated`` puts them in the suite's ``missions/`` folder. A mission that was
already written there (a resumed suite) is read back and must be the same draw (its tag),
else the suite is refused: a generator that changed makes other missions, not other results.

A mission's kind (the leaderboard's per-kind rates) is its generator's kind, or, for a file,
the kind of the generator's tag beside it (``NAME.json``, a mission written by ``uavform
missions generate``), else ``scenario``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from contract.errors import ScenarioError

FILE_KIND = "scenario"  # the kind of a scenario file that is not a generated mission
MISSIONS_DIR = "missions"  # under the suite's folder: the generated missions' files


class SuiteError(ScenarioError):
    """Bad suite input: a mission that is not there, a spec that names nothing, a clash of
    names, an output folder that holds another suite (exit 2, nothing written)."""


@dataclass(frozen=True)
class SuiteMission:
    """One mission of a suite."""

    name: str  # unique within the suite: the cells' folder names start with it
    kind: str  # the generator's kind, or FILE_KIND
    seed: int | None  # the generator's seed (None: a file)
    path: Path  # the scenario file the cells load (a generated one: under missions/)
    generated: Any = field(default=None, compare=False, repr=False)  # the Mission, unwritten


def expand(specs: list[str], out: Path) -> list[SuiteMission]:
    """The missions the specs name, in order, each once (a repeat is refused)."""
    missions: list[SuiteMission] = []
    for spec in specs:
        text = str(spec)
        if text.startswith("gen:"):
            missions += _generated(text, out / MISSIONS_DIR)
        else:
            missions += _files(Path(text))
    if not missions:
        raise SuiteError("uavform suite: no missions given")
    seen: dict[str, SuiteMission] = {}
    for m in missions:
        if m.name in seen:
            raise SuiteError(
                f"{m.path}: mission name {m.name!r} is given twice (also {seen[m.name].path}); "
                "each mission of a suite needs its own file stem"
            )
        seen[m.name] = m
    return missions


def _files(path: Path) -> list[SuiteMission]:
    if path.is_dir():
        found = sorted(p for p in path.glob("*.toml") if p.is_file())
        if not found:
            raise SuiteError(f"{path}: a folder with no scenario files (*.toml)")
        return [_file(p) for p in found]
    if not path.is_file():
        raise SuiteError(f"{path}: no such scenario file or folder")
    return [_file(path)]


def _file(path: Path) -> SuiteMission:
    from harness.run_folder import RunFolder

    name = path.parent.name if path.name == RunFolder.SCENARIO else path.stem
    kind, seed = FILE_KIND, None
    tag = path.with_suffix(".json")
    if path.suffix == ".toml" and tag.is_file():
        try:
            data = json.loads(tag.read_text(encoding="utf-8"))
            if isinstance(data, dict) and {"kind", "seed", "generator"} <= set(data):
                kind, seed = str(data["kind"]), int(data["seed"])
        except (ValueError, UnicodeDecodeError):
            pass  # not a generator's tag: a plain scenario file
    return SuiteMission(name, kind, seed, path)


def _generated(spec: str, folder: Path) -> list[SuiteMission]:
    from harness.missions import MissionError, generate, parse_spec

    out = []
    try:
        for kind, seed in parse_spec(spec):
            mission = generate(kind, seed)
            path = folder / f"{mission.name}.toml"
            out.append(SuiteMission(mission.name, kind, seed, path, mission))
    except MissionError as err:
        raise SuiteError(f"uavform suite: {err}") from None
    return out


def write_generated(missions: list[SuiteMission]) -> None:
    """The generated missions' files under the suite's ``missions/`` (those not there yet); one
    already there must be the same draw."""
    from harness.missions import write_mission

    for m in missions:
        if m.generated is None:
            continue
        tag = m.path.with_suffix(".json")
        if m.path.exists():
            if json.loads(tag.read_text(encoding="utf-8")) != json.loads(m.generated.tag_text()):
                raise SuiteError(
                    f"{tag}: another draw of {m.name} than this generator's (written by "
                    "another version): use a new --out"
                )
            continue
        write_mission(m.path.parent, m.generated)

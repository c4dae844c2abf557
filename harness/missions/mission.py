"""A generated mission, the kinds, ``generate(kind, seed)`` and ``parse_spec("gen:KIND:SEEDS")``.

``generate`` is deterministic per (kind, seed): attempt a = 0, 1, ... draws from
``numpy.random.default_rng([KIND_INDEX[kind], seed, a])`` (PCG64: the same stream on every
machine) until a draw fits and passes ``feasibility``; the attempt is in the tag. Every number
written is rounded to 0.1 m (or 0.1 deg, 0.01 m/s) first and written repr-exact, so the same
(kind, seed, ``GENERATOR``) gives the same bytes.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import re
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .draw import MissionError, Redraw
from .kinds_open import BUILDERS as OPEN_BUILDERS
from .kinds_scaled import BUILDERS as SCALED_BUILDERS
from .kinds_walls import BUILDERS as WALL_BUILDERS
from .toml_out import comment_block, dumps

__all__ = [
    "GENERATOR",
    "KINDS",
    "KIND_INDEX",
    "Mission",
    "MissionError",
    "generate",
    "mission_name",
    "parse_spec",
]

GENERATOR = 2  # the generator's version: a change of what it draws for a seed is a new version
# Each kind's index seeds its draws: fixed forever (a new kind takes the next number).
KIND_INDEX = {
    "open": 0, "peaks": 1, "dem": 2, "gates": 3, "ceiling": 4, "climb": 5, "corners": 6,
    "scale": 7, "crowd": 8, "heading": 9, "near_target": 10, "wind": 11,
}  # fmt: skip
KINDS = tuple(KIND_INDEX)
BUILDERS = {**OPEN_BUILDERS, **SCALED_BUILDERS, **WALL_BUILDERS}
ATTEMPTS = 40  # draws tried for one (kind, seed) before it is given up (seeds 200-399: at most 4)
TIME_FACTOR, TIME_SLACK = (
    3.0,
    300.0,
)  # the plan's time limit: 3 x the cruise along the corridor + 5 min
TIME_RANGE = (600.0, 4000.0)  # s: at least 10 min, at most the schema's default
SEED_MAX = 2**53  # the scenario's seed range (contract.scenario.SEED)
SPECS_MAX = 100_000  # missions one spec may name
# The scenario's tables in the order the file lists them.
ORDER = ("name", "seed", "world", "terrain", "zones", "formation", "limits", "planner", "flight",
         "disturbances", "bounds", "uav", "target")  # fmt: skip


@dataclass(frozen=True)
class Mission:
    """One generated mission: the scenario as the loader takes it (a dict shaped like the
    file, paths relative to its folder), its tag (kind, seed, attempt, generator, drawn
    parameters, feasibility evidence), its other files (name -> bytes, e.g. a DEM window) and,
    for one read back from a folder, that folder."""

    kind: str
    seed: int
    scenario: dict
    tag: dict
    files: dict = field(default_factory=dict)
    base_dir: str | None = None

    @property
    def name(self) -> str:
        return str(self.scenario["name"])

    def text(self) -> str:
        """The scenario file: a leading comment block, then the TOML."""
        return comment_block(self.header()) + "\n" + dumps(self.scenario)

    def tag_text(self) -> str:
        """The sidecar ``NAME.json``: the tag, keys sorted, numbers repr-exact."""
        return json.dumps(self.tag, indent=2, sort_keys=True) + "\n"

    def header(self) -> list[str]:
        params = ", ".join(
            f"{k} = {v}" if not isinstance(v, list | dict) else f"{k} (in the tag)"
            for k, v in self.tag.get("params", {}).items()
        )
        lines = [
            f'{self.name}: a generated mission of kind "{self.kind}", seed {self.seed} '
            f"(generator {GENERATOR}, attempt {self.tag.get('attempt')}).",
            f"Made by: uavform missions generate --kind {self.kind} --seed {self.seed} "
            "(docs/missions.md).",
            f"Drawn: {params}." if params else "Drawn: nothing beyond the kind's fixed layout.",
            "Feasible by construction and checked (uavform missions check): "
            + ", ".join(sorted(self.tag.get("feasibility", {})))
            + ".",
            f"The tag (kind, seed, drawn parameters, the checks' evidence): {self.name}.json.",
        ]
        return [piece for line in lines for piece in _wrap(line)]

    @contextlib.contextmanager
    def folder(self) -> Iterator[Path]:
        """The folder its relative paths are read from: its own, or a temporary one holding
        its files (removed afterwards)."""
        if self.base_dir is not None:
            yield Path(self.base_dir)
            return
        with tempfile.TemporaryDirectory(prefix="uavform-mission-") as tmp:
            for name, data in self.files.items():
                (Path(tmp) / name).write_bytes(data)
            yield Path(tmp)


def _wrap(line: str, width: int = 96) -> list[str]:
    out, cur = [], ""
    for word in line.split(" "):
        if cur and len(cur) + 1 + len(word) > width:
            out.append(cur)
            cur = "  " + word
        else:
            cur = f"{cur} {word}" if cur else word
    return [*out, cur]


def ordered(scenario: dict) -> dict:
    """The scenario's tables in ``ORDER`` (any other key after them)."""
    first = {k: scenario[k] for k in ORDER if k in scenario}
    return {**first, **{k: v for k, v in scenario.items() if k not in first}}


def mission_name(kind: str, seed: int) -> str:
    """``gen-KIND-SEED``: the mission's ``name`` and the stem of its files."""
    return f"gen-{kind}-{seed}"


def check_kind(kind: str) -> str:
    if kind not in KIND_INDEX:
        raise MissionError(f"unknown mission kind {kind!r} (kinds: {', '.join(KINDS)})")
    return kind


def generate(kind: str, seed: int) -> Mission:
    """The mission of ``kind`` for ``seed`` (see the module's text); MissionError when no
    attempt fits."""
    from .feasibility import feasibility

    check_kind(kind)
    if not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed <= SEED_MAX:
        raise MissionError(f"seed {seed!r} is not a whole number in 0-{SEED_MAX}")
    name, last = mission_name(kind, seed), "no attempt"
    for attempt in range(ATTEMPTS):
        rng = np.random.default_rng([KIND_INDEX[kind], seed, attempt])
        try:
            draft = BUILDERS[kind](rng, name, seed)
        except Redraw as err:
            last = f"attempt {attempt}: {err}"
            continue
        tag = {"kind": kind, "seed": seed, "attempt": attempt, "generator": GENERATOR,
               "params": draft.params}  # fmt: skip
        mission = Mission(kind, seed, ordered(draft.scenario), tag, dict(draft.files))
        report = feasibility(mission)
        if report.ok:  # the plan's time limit from the corridor, then checked as written
            mission = with_time_limit(mission, report.corridor_length)
            report = feasibility(mission)
        if report.ok:
            return dataclasses.replace(mission, tag={**tag, "feasibility": report.evidence()})
        last = f"attempt {attempt}: {report.first_failure()}"
    raise MissionError(f"{name}: no feasible draw in {ATTEMPTS} attempts (last: {last})")


def with_time_limit(mission: Mission, length: float) -> Mission:
    """``mission`` with ``[planner] t_max``: TIME_FACTOR x the corridor's ``length`` (m) at the
    cruise speed, plus TIME_SLACK, within TIME_RANGE: a plan that stalls ends there, so that no
    mission's flight runs for the schema's 4000 s (a stall is scored as one whatever its end)."""
    from contract.planning import Limits, PlannerParams

    speed = mission.scenario.get("limits", {}).get("v_horizontal", Limits().v_horizontal)
    cruise = PlannerParams().cruise_fraction * float(speed)
    limit = TIME_FACTOR * length / cruise + TIME_SLACK
    limit = float(min(TIME_RANGE[1], max(TIME_RANGE[0], 10.0 * math.ceil(limit / 10.0))))
    scenario = ordered({**mission.scenario, "planner": {"t_max": limit}})
    return dataclasses.replace(mission, scenario=scenario)


_SPEC = re.compile(r"gen:(?P<kind>[a-z_]+):(?P<seeds>[0-9][0-9,\-]*)")


def parse_spec(spec: str) -> list[tuple[str, int]]:
    """``"gen:KIND:SEEDS"`` as (kind, seed) pairs: SEEDS is ``N``, ``N-M`` (both included) or a
    comma list of them; KIND ``all`` is every kind, each over the seeds."""
    m = _SPEC.fullmatch(spec.strip())
    if m is None:
        raise MissionError(
            f"{spec!r} is not a mission spec gen:KIND:SEEDS (e.g. gen:gates:1000-1016)"
        )
    kinds = KINDS if m["kind"] == "all" else (check_kind(m["kind"]),)
    seeds: list[int] = []
    for part in m["seeds"].split(","):
        lo, _, hi = part.partition("-")
        if not lo or (_ and not hi):
            raise MissionError(f"{spec!r}: {part!r} is not a seed N or a range N-M")
        a, b = int(lo), int(hi or lo)
        if b < a or b > SEED_MAX or len(seeds) + (b - a + 1) * len(kinds) > SPECS_MAX:
            raise MissionError(f"{spec!r}: {part!r} is not a range N-M with N <= M <= {SEED_MAX} "
                               f"naming at most {SPECS_MAX} missions")  # fmt: skip
        seeds += range(a, b + 1)
    return [(k, s) for k in kinds for s in seeds]

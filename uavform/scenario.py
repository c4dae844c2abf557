"""The scenario: one mission, read from TOML (or a run's ``scenario.json``), validated once.

``load_scenario(path)`` returns a frozen ``Scenario`` with every default filled in, or raises
``ScenarioError`` whose message is one line naming the file, the key and the problem. The
field names of ``Scenario`` are the TOML keys, so ``scenario_to_dict`` writes a file that
``load_scenario`` reads back to the same scenario.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import tomllib
import typing
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harness.params import Bounds, CampaignParams, Disturbances, FlightParams
from planner.params import FormationSpec, Limits, PlannerParams
from terrain.spec import TerrainSpec, WorldBox, Zone

from ._convert import ScenarioError, convert, from_table, to_plain

__all__ = ["UAV", "Scenario", "ScenarioError", "Target", "load_scenario", "scenario_to_dict"]


@dataclass(frozen=True)
class UAV:
    """``[[uav]]``: one vehicle; the first listed is the leader."""

    name: str
    start: tuple[float, float, float]  # m, world ENU


@dataclass(frozen=True)
class Target:
    """``[target]``: the mission target of the group (the leader's goal)."""

    position: tuple[float, float, float]  # m, world ENU


@dataclass(frozen=True)
class Scenario:
    """One mission, completely. Field names are the scenario file's keys."""

    name: str
    world: WorldBox
    uav: tuple[UAV, ...]
    target: Target
    seed: int = 0
    terrain: TerrainSpec = field(default_factory=TerrainSpec)
    zones: tuple[Zone, ...] = ()
    formation: FormationSpec = field(default_factory=FormationSpec)
    limits: Limits = field(default_factory=Limits)
    planner: PlannerParams = field(default_factory=PlannerParams)
    flight: FlightParams = field(default_factory=FlightParams)
    disturbances: Disturbances = field(default_factory=Disturbances)
    bounds: Bounds = field(default_factory=Bounds)
    campaign: CampaignParams = field(default_factory=CampaignParams)
    # Where relative paths (terrain file, quadrotor MJCF) are resolved; not a scenario key.
    base_dir: str = field(default=".", metadata={"internal": True})
    source: str = field(default="<memory>", metadata={"internal": True})

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(u.name for u in self.uav)

    @property
    def starts(self) -> np.ndarray:
        """(U, 3) m, the start of each UAV."""
        return np.array([u.start for u in self.uav], dtype=float)

    def rng(self, stream: str) -> np.random.Generator:
        """A generator for one named use of randomness, derived from ``seed`` only."""
        key = zlib.crc32(stream.encode())
        return np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(key,)))

    def resolve(self, path: str) -> Path:
        """A path from the scenario, resolved against the scenario file's folder."""
        p = Path(path).expanduser()
        return p if p.is_absolute() else Path(self.base_dir) / p

    @functools.cached_property
    def world_model(self):  # -> terrain.world.World
        """The terrain surface and the zones' geometry, built once (seeded by ``seed``)."""
        from terrain.world import build_world

        heights = _load_dem(self) if self.terrain.kind == "file" else None
        return build_world(
            self.world, self.terrain, self.zones, self.rng("terrain"), heights=heights
        )

    def with_world(self, world) -> Scenario:
        """A copy that flies over ``world`` (a ``terrain.world.World`` already built) instead of
        rebuilding it from ``seed``: a campaign run keeps its base scenario's seeded terrain
        while its own seed (and so its disturbances) differ."""
        out = dataclasses.replace(self)
        vars(out)["world_model"] = world  # the cached_property's slot
        return out

    def replace(self, **changes: Any) -> Scenario:
        """A copy with some fields changed (validation is the caller's business)."""
        return dataclasses.replace(self, **changes)


_TABLES = {f.name: f for f in dataclasses.fields(Scenario) if not f.metadata.get("internal")}
_HINTS = typing.get_type_hints(Scenario)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file (TOML, or a run's ``scenario.json``)."""
    path = Path(path)
    file = str(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ScenarioError("no such file", file=file) from None
    except IsADirectoryError:
        raise ScenarioError("is a directory, not a scenario file", file=file) from None
    except OSError as err:
        raise ScenarioError(f"cannot read: {err.strerror}", file=file) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ScenarioError("not a text file (not UTF-8)", file=file) from None
    try:
        if path.suffix == ".json":
            data = json.loads(text)
        else:
            data = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as err:
        kind = "JSON" if path.suffix == ".json" else "TOML"
        raise ScenarioError(f"not valid {kind}: {err}", file=file) from None
    try:
        return scenario_from_dict(
            data, base_dir=str(path.resolve().parent), source=file, default_name=path.stem
        )
    except ScenarioError as err:
        raise err.with_file(file) from None


def scenario_from_dict(
    data: dict, *, base_dir: str = ".", source: str = "<memory>", default_name: str = "scenario"
) -> Scenario:
    """Validate a parsed scenario (a dict shaped like the TOML file)."""
    if not isinstance(data, dict):
        raise ScenarioError("the file must hold a table of keys at its top level")
    data = dict(data)
    data.setdefault("name", default_name)
    unknown = sorted(set(data) - set(_TABLES))
    if unknown:
        raise ScenarioError(
            f"unknown key (allowed: {', '.join(_TABLES)})",
            key=f"[{unknown[0]}]" if isinstance(data[unknown[0]], dict) else unknown[0],
        )
    kwargs: dict[str, Any] = {}
    for name, f in _TABLES.items():
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                key = (
                    f"[[{name}]]"
                    if name == "uav"
                    else (f"[{name}]" if name in ("world", "target") else name)
                )
                raise ScenarioError(
                    "missing required table" if key.startswith("[") else "missing required key",
                    key=key,
                )
            continue
        value = data[name]
        if name in ("uav", "zones"):
            item = UAV if name == "uav" else Zone
            if not isinstance(value, list):
                raise ScenarioError("must be an array of tables", key=f"[[{name}]]")
            kwargs[name] = tuple(
                from_table(item, v, f"[[{name}]] #{i + 1}") for i, v in enumerate(value)
            )
        elif name in ("name", "seed"):
            kwargs[name] = convert(int if name == "seed" else str, value, name)
        else:
            kwargs[name] = from_table(_HINTS[name], value, f"[{name}]")
    scenario = Scenario(**kwargs, base_dir=base_dir, source=source)
    _validate(scenario)
    return scenario


def scenario_to_dict(scenario: Scenario) -> dict:
    """The scenario as plain data with every default filled in (what ``scenario.json`` holds)."""
    out = {name: to_plain(getattr(scenario, name)) for name in _TABLES}
    # Paths are written absolute, so that the run's scenario.json reads back from anywhere.
    if scenario.terrain.path is not None:
        out["terrain"]["path"] = str(scenario.resolve(scenario.terrain.path).resolve())
    quad = scenario.resolve(scenario.flight.quadrotor)
    if quad.is_file():
        out["flight"]["quadrotor"] = str(quad.resolve())
    return out


def _validate(s: Scenario) -> None:
    """Checks that span several keys (each key's own type and range are checked on reading)."""
    if not s.uav:
        raise ScenarioError("at least one UAV (the leader) is required", key="[[uav]]")
    seen: set[str] = set()
    for i, u in enumerate(s.uav):
        if u.name in seen:
            raise ScenarioError(f"duplicate name {u.name!r}", key=f"[[uav]] #{i + 1} name")
        seen.add(u.name)
    n_wing = len(s.uav) - 1
    f = s.formation
    if f.shape == "custom":
        if f.slots is None:
            raise ScenarioError('shape = "custom" needs slots', key="[formation] slots")
        if len(f.slots) != n_wing:
            raise ScenarioError(
                f"{len(f.slots)} slots for {n_wing} wingmen: give one slot per wingman",
                key="[formation] slots",
            )
    elif f.slots is not None:
        raise ScenarioError(
            f'slots are only read with shape = "custom" (shape is {f.shape!r})',
            key="[formation] slots",
        )
    for i, z in enumerate(s.zones):
        key = f"[[zones]] #{i + 1} z"
        if z.kind == "weather" and z.z is None:
            raise ScenarioError("a weather zone needs z = [bottom, top]", key=key)
        if z.kind == "radar" and z.z is not None:
            raise ScenarioError("a radar dome stands on the terrain: z is not read", key=key)
    t = s.terrain
    if t.kind == "file" and t.path is None:
        raise ScenarioError('kind = "file" needs path', key="[terrain] path")
    if t.kind != "file" and t.path is not None:
        raise ScenarioError(
            f'path is only read with kind = "file" (kind is {t.kind!r})', key="[terrain] path"
        )
    if t.kind != "peaks" and t.peaks is not None:
        raise ScenarioError(
            f'peaks are only read with kind = "peaks" (kind is {t.kind!r})', key="[terrain] peaks"
        )
    span = min(s.world.x[1] - s.world.x[0], s.world.y[1] - s.world.y[0])
    if t.resolution > span / 2:
        raise ScenarioError(
            f"{t.resolution} m is coarser than half the box ({span / 2:g} m)",
            key="[terrain] resolution",
        )
    if s.flight.control_dt < s.flight.physics_dt - 1e-12:
        raise ScenarioError("must be at least physics_dt", key="[flight] control_dt")
    _validate_points(s)


def _validate_points(s: Scenario) -> None:
    world = s.world_model
    lo, hi = np.array(s.world.lo), np.array(s.world.hi)
    points = [(f"[[uav]] #{i + 1} start", np.array(u.start)) for i, u in enumerate(s.uav)]
    points.append(("[target] position", np.array(s.target.position)))
    pts = np.array([p for _, p in points])
    above = world.height_above_surface(pts)
    inside = world.zone_signed_distance(pts)  # (Z, P), negative inside
    for j, (key, p) in enumerate(points):
        where = f"({p[0]:g}, {p[1]:g}, {p[2]:g})"
        if np.any(p < lo) or np.any(p > hi):
            raise ScenarioError(f"{where} is outside the [world] box", key=key)
        if above[j] < s.terrain.clearance:
            raise ScenarioError(
                f"{where} is {above[j]:.1f} m above the terrain, under the clearance of "
                f"{s.terrain.clearance:g} m",
                key=key,
            )
        for zi in range(inside.shape[0]):
            if inside[zi, j] <= 0.0:
                raise ScenarioError(
                    f"{where} is inside zone #{zi + 1} ({s.zones[zi].kind})", key=key
                )


def _load_dem(s: Scenario) -> np.ndarray:
    """The DEM of kind = "file", checked: a finite 2-D array of at least 2 x 2 heights."""
    path = s.resolve(s.terrain.path or "")
    key = "[terrain] path"
    try:
        heights = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise ScenarioError(f"no such file {str(path)!r}", key=key) from None
    except (OSError, ValueError) as err:
        raise ScenarioError(f"{str(path)!r} is not a .npy array ({err})", key=key) from None
    if not isinstance(heights, np.ndarray) or heights.ndim != 2 or min(heights.shape) < 2:
        raise ScenarioError(
            f"{str(path)!r} must hold a 2-D array of at least 2 x 2 heights", key=key
        )
    if not np.issubdtype(heights.dtype, np.number) or not np.all(np.isfinite(heights)):
        raise ScenarioError(f"{str(path)!r} must hold finite numbers", key=key)
    return heights.astype(float)

"""``export_run``: one finished run folder to CSV, QGroundControl or WPL files (the package
docstring lists them). Nothing is overwritten: the output files must not exist yet."""

from __future__ import annotations

from pathlib import Path

from contract.atomic import save_text
from contract.errors import ScenarioError
from harness.run_folder import RunFolder

from .mission import ALTITUDE_FRAMES, MissionOptions, fence_polygon, make_mission

__all__ = ["FORMATS", "export_run", "output_files"]

FORMATS = ("csv", "qgc", "wpl")


def output_files(fmt: str, names) -> list[str]:
    """The paths, relative to the output folder, that ``export_run`` writes."""
    from .tables import planned_files

    if fmt == "csv":
        return planned_files(names)
    if fmt == "qgc":
        return [f"{n}.plan" for n in names]
    if fmt == "wpl":
        return [*(f"{n}.waypoints" for n in names), "fence.waypoints"]
    raise ScenarioError(f"unknown format {fmt!r} (allowed: {', '.join(FORMATS)})", key="--format")


def export_run(
    folder: str | Path,
    fmt: str,
    out: str | Path | None = None,
    *,
    origin=None,
    options: MissionOptions | None = None,
) -> list[Path]:
    """Write the ``fmt`` files of the run in ``folder`` into ``out`` (default
    ``folder/export``); returns the paths written.

    origin: a ``contract.world.GeoOrigin`` replacing the scenario's (qgc, wpl); the default is
    ``terrain.geo_origin(scenario)``. Raises ``ScenarioError`` for a broken run folder, a
    scenario without an origin (qgc, wpl), a bad option; ``RunDirError`` rather than overwrite.
    """
    options = options or MissionOptions()
    if options.altitude not in (*ALTITUDE_FRAMES, "auto"):
        raise ScenarioError(
            f"{options.altitude!r}: expected auto, {', '.join(ALTITUDE_FRAMES)}", key="--altitude"
        )
    if not options.tolerance > 0:
        raise ScenarioError(f"must be positive (got {options.tolerance:g})", key="--tolerance")
    run = RunFolder(folder).read(metrics=False)
    names = run.scenario.names
    files = output_files(fmt, names)
    out = Path(out) if out is not None else run.folder / RunFolder.EXPORT
    if fmt == "csv":
        from .tables import write_tables

        RunFolder.claim(out, files, whole=False)
        return write_tables(run.plan, run.flight, out)
    origin = origin or _origin(run)
    RunFolder.claim(out, files, whole=False)
    return _write_missions(run, fmt, out, origin, options)


def _origin(run):
    from terrain.scenario_world import geo_origin

    origin = geo_origin(run.scenario)
    if origin is None:
        raise ScenarioError(
            "the scenario has no place on the Earth: add [world] origin = {lat, lon, alt} to it, "
            "or pass --origin LAT,LON[,ALT]",
            file=str(run.folder / RunFolder.SCENARIO),
            key="[world] origin",
        )
    return origin


def _write_missions(run, fmt: str, out: Path, origin, options: MissionOptions) -> list[Path]:
    import numpy as np

    from .qgc import plan_json
    from .wpl import fence_text, mission_text

    s, plan = run.scenario, run.plan
    fence = fence_polygon(s.world, origin)
    ground = run.setup.world.surface_height(np.asarray(plan.p)[:, 0, :2])
    written = []
    for i, name in enumerate(s.names):
        mission = make_mission(name, plan.t, plan.p[i], origin, float(ground[i]), options)
        if fmt == "qgc":
            path, text = (
                out / f"{name}.plan",
                plan_json(mission, fence, origin, s.world, options.tolerance),
            )
        else:
            path, text = out / f"{name}.waypoints", mission_text(mission)
        save_text(path, text)
        written.append(path)
    if fmt == "wpl":
        save_text(out / "fence.waypoints", fence_text(fence))
        written.append(out / "fence.waypoints")
    return written

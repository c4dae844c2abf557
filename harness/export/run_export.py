"""``export_run``: one finished run folder to CSV, QGroundControl or WPL files, a Rerun
recording or an MCAP log (the package docstring lists them). Nothing is overwritten: the output
files must not exist yet."""

from __future__ import annotations

from pathlib import Path

from contract.atomic import save_text
from contract.errors import ScenarioError
from harness.run_folder import RunFolder

from .mission import ALTITUDE_FRAMES, ENDS, MissionOptions, fence_polygon, make_mission

__all__ = ["FORMATS", "export_run", "output_files"]

FORMATS = ("csv", "qgc", "wpl", "rerun", "mcap")
MISSION_FORMATS = ("qgc", "wpl")
LOG_FILES = {"rerun": "run.rrd", "mcap": "run.mcap"}
# the module each log format needs, and its distribution: both in the ``export`` extra
LOG_NEEDS = {"rerun": ("rerun", "rerun-sdk"), "mcap": ("mcap", "mcap")}


def output_files(fmt: str, names) -> list[str]:
    """The paths, relative to the output folder, that ``export_run`` writes."""
    from .tables import planned_files

    if fmt == "csv":
        return planned_files(names)
    if fmt == "qgc":
        return [f"{n}.plan" for n in names]
    if fmt == "wpl":
        return [*(f"{n}.waypoints" for n in names), "fence.waypoints"]
    if fmt in LOG_FILES:
        return [LOG_FILES[fmt]]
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
    scenario without an origin (qgc, wpl), a bad option, a log format whose extra is not
    installed; ``RunDirError`` rather than overwrite.
    """
    options = options or MissionOptions()
    if fmt in LOG_NEEDS:
        need_extra(fmt)
    if options.altitude not in (*ALTITUDE_FRAMES, "auto"):
        raise ScenarioError(
            f"{options.altitude!r}: expected auto, {', '.join(ALTITUDE_FRAMES)}", key="--altitude"
        )
    if options.end not in ENDS:
        raise ScenarioError(f"{options.end!r}: expected {', '.join(ENDS)}", key="--end")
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
    if fmt in LOG_FILES:
        return [_write_log(run, fmt, out)]
    origin = origin or _origin(run)
    RunFolder.claim(out, files, whole=False)
    return _write_missions(run, fmt, out, origin, options)


def need_extra(fmt: str) -> None:
    """Refuse, in one line naming the extra, a log format whose library is not installed."""
    import importlib.util

    module, dist = LOG_NEEDS[fmt]
    if importlib.util.find_spec(module) is None:
        raise ScenarioError(
            f"{fmt} needs {dist}, in the export extra: pip install 'uavform[export]'",
            key="--format",
        )


def _write_log(run, fmt: str, out: Path) -> Path:
    from .run_log import run_log

    RunFolder.claim(out, [LOG_FILES[fmt]], whole=False)
    log = run_log(run)
    if fmt == "rerun":
        from .rerun_log import write_rrd

        return write_rrd(log, out / LOG_FILES[fmt], recording_id=run.folder.name)
    from .mcap_log import write_mcap

    return write_mcap(log, out / LOG_FILES[fmt])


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
    ends = np.asarray(plan.p)[:, [0, -1], :2]  # (U, 2, 2): under the start and the end
    ground = run.setup.world.surface_height(ends.reshape(-1, 2)).reshape(-1, 2)
    written = []
    for i, name in enumerate(s.names):
        mission = make_mission(name, plan.t, plan.p[i], origin, ground[i], options)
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

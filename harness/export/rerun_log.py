"""A run as a Rerun recording (``.rrd``, rerun-sdk, the ``export`` extra); ``rerun FILE`` opens it.

Entities (world ENU metres, Z up; every time series on one timeline, ``time``, the flight's
log time in seconds; the scene and the paths static):

- ``world/terrain``, ``world/zones/zone<k>``: ``Mesh3D`` of ``run_log.scene_meshes``;
- ``world/plan/<uav>``, ``world/flight/<uav>``: ``LineStrips3D``, the planned and flown paths;
- ``world/uav/<uav>``: ``Transform3D`` (translation, quaternion x y z w) over time, its body axes
  (``TransformAxes3D``) drawn with it;
- ``world/slots/<wingman>``: ``Points3D``, the wingman's rigid slot over time;
- ``plots/tracking_error/<uav>``, ``plots/formation_error/<wingman>`` (m) and
  ``plots/rotor_speed/<uav>`` (rad/s, four series): ``Scalars``.

The recording is written through ``contract.atomic.atomic_path``: it appears under its name
only once complete.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from contract.atomic import atomic_path

__all__ = ["APPLICATION_ID", "write_rrd"]

APPLICATION_ID = "uavform"
AXIS_LENGTH = 2.0  # m, the drawn body axes of a UAV (a mark to see the attitude by, no size)
PATH_RADIUS = 0.15  # m, the drawn width of the paths (half), a mark only
SLOT_RADIUS = 0.5  # m, the drawn slot points, a mark only
PLAN_RGBA, FLIGHT_RGBA, SLOT_RGBA = (40, 110, 255, 255), (255, 140, 0, 255), (0, 200, 120, 255)


def write_rrd(log, path: str | Path, recording_id: str) -> Path:
    """Write the ``run_log.RunLog`` ``log`` to ``path``; returns the path."""
    import rerun as rr

    path = Path(path)
    with atomic_path(path) as tmp:
        rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id)
        rec.save(tmp)
        rec.set_log_tick_enabled(False)
        rec.set_log_time_enabled(False)
        _scene(rr, rec, log)
        _poses(rr, rec, log)
        _plots(rr, rec, log)
        rec.flush()
        rec.disconnect()
    return path


def _scene(rr, rec, log) -> None:
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    for part in log.meshes:
        where = "world/terrain" if part.kind == "terrain" else f"world/zones/{part.name}"
        mesh = rr.Mesh3D(
            vertex_positions=part.vertices, triangle_indices=part.faces, albedo_factor=part.rgba
        )
        rec.log(where, mesh, static=True)
    for i, name in enumerate(log.names):
        for kind, p, rgba in (
            ("plan", log.plan_p[i], PLAN_RGBA),
            ("flight", log.p[i], FLIGHT_RGBA),
        ):
            strip = rr.LineStrips3D([p], radii=PATH_RADIUS, colors=[rgba], labels=[name])
            rec.log(f"world/{kind}/{name}", strip, static=True)


def _poses(rr, rec, log) -> None:
    time = [rr.TimeColumn("time", duration=log.t)]
    for i, name in enumerate(log.names):
        where = f"world/uav/{name}"
        rec.log(where, rr.TransformAxes3D(AXIS_LENGTH), static=True)
        columns = rr.Transform3D.columns(translation=log.p[i], quaternion=log.quat[i])
        rec.send_columns(where, indexes=time, columns=columns)
    for w, name in enumerate(log.names[1:]):
        where = f"world/slots/{name}"
        rec.log(where, rr.Points3D.from_fields(radii=SLOT_RADIUS, colors=SLOT_RGBA), static=True)
        columns = rr.Points3D.columns(positions=log.slots[w])
        rec.send_columns(where, indexes=time, columns=columns)


def _plots(rr, rec, log) -> None:
    time = [rr.TimeColumn("time", duration=log.t)]
    series = [(f"plots/tracking_error/{n}", log.tracking[i]) for i, n in enumerate(log.names)]
    series += [
        (f"plots/formation_error/{n}", log.formation[w]) for w, n in enumerate(log.names[1:])
    ]
    for i, name in enumerate(log.names):
        where = f"plots/rotor_speed/{name}"
        rotors = [f"{name} rotor {k + 1}" for k in range(log.rotor.shape[-1])]
        rec.log(where, rr.SeriesLines(names=rotors), static=True)
        series.append((where, log.rotor[i]))
    for where, values in series:
        values = np.asarray(values, float)
        rec.send_columns(where, indexes=time, columns=rr.Scalars.columns(scalars=values))

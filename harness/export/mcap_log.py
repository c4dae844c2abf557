"""A run as an MCAP log for Foxglove (``mcap``'s writer, the ``export`` extra).

JSON-encoded messages (``message_encoding`` "json"), each channel with its JSON schema
(``harness.export.foxglove_schemas``); log and publish times are the flight's log time in
nanoseconds (a run starts at 0, so Foxglove shows it from the epoch). Frame ``world``: ENU
metres, Z up. Topics:

- ``/scene``, ``foxglove.SceneUpdate``, once at t = 0: the terrain and each zone
  (``triangles``, indexed, one colour each), the planned paths (``plan/<uav>``) and the flown
  ones (``flight/<uav>``) as line strips;
- ``/slots``, ``foxglove.SceneUpdate`` at every log time: a sphere at each wingman's rigid slot
  (``slot/<wingman>``, replaced at the next time);
- ``/uav/<uav>/pose``, ``foxglove.PoseInFrame`` at every log time;
- ``/uav/<uav>/plot``, ``uavform.UavPlot`` at every log time: ``tracking_error``,
  ``formation_error`` (null for the leader) and ``rotor_speed`` (four), for the Plot panel.

Numbers are written as Python's shortest round-trip repr (the float64 to the bit); NaN, which
JSON lacks, as null. Chunks are zstd-compressed. The file appears under its name only once
complete (``contract.atomic.atomic_path``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from contract.atomic import atomic_path

from .foxglove_schemas import POSE_IN_FRAME, SCENE_UPDATE, UAV_PLOT, schema_text

__all__ = ["FRAME", "write_mcap"]

FRAME = "world"
PATH_WIDTH = 0.3  # m, the drawn paths' thickness, a mark only
SLOT_SIZE = 1.0  # m, the drawn slot spheres' diameter, a mark only
PLAN_RGBA, FLIGHT_RGBA, SLOT_RGBA = (
    (0.16, 0.43, 1.0, 1.0),
    (1.0, 0.55, 0.0, 1.0),
    (0.0, 0.78, 0.47, 1.0),
)
IDENTITY = {"position": {"x": 0.0, "y": 0.0, "z": 0.0},
            "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}  # fmt: skip


def _stamp(ns: int) -> dict:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _xyz(p) -> dict:
    return {"x": float(p[0]), "y": float(p[1]), "z": float(p[2])}


def _rgba(c) -> dict:
    return {"r": c[0], "g": c[1], "b": c[2], "a": c[3]}


def _num(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def _points(p: np.ndarray) -> list[dict]:
    return [{"x": x, "y": y, "z": z} for x, y, z in np.asarray(p, float).tolist()]


def _entity(ident: str, stamp: dict, **primitives) -> dict:
    return {"timestamp": stamp, "frame_id": FRAME, "id": ident,
            "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": False, "metadata": [],
            **primitives}  # fmt: skip


def scene_message(log) -> dict:
    """The one ``/scene`` update: meshes and paths."""
    stamp = _stamp(0)
    entities = []
    for part in log.meshes:
        tri = {"pose": IDENTITY, "points": _points(part.vertices),
               "color": _rgba([c / 255 for c in part.rgba]), "colors": [],
               "indices": np.asarray(part.faces, int).ravel().tolist()}  # fmt: skip
        entities.append(_entity(part.name, stamp, triangles=[tri]))
    for i, name in enumerate(log.names):
        for kind, p, rgba in (
            ("plan", log.plan_p[i], PLAN_RGBA),
            ("flight", log.p[i], FLIGHT_RGBA),
        ):
            line = {"type": 0, "pose": IDENTITY, "thickness": PATH_WIDTH,
                    "scale_invariant": False, "points": _points(p), "color": _rgba(rgba),
                    "colors": [], "indices": []}  # fmt: skip
            entities.append(_entity(f"{kind}/{name}", stamp, lines=[line]))
    return {"deletions": [], "entities": entities}


def _sample(log, k: int, ns: int) -> list[tuple[str, dict]]:
    """(topic, message) of log time k."""
    stamp = _stamp(ns)
    out = []
    for i, name in enumerate(log.names):
        x, y, z, w = (float(q) for q in log.quat[i, k])
        pose = {"position": _xyz(log.p[i, k]), "orientation": {"x": x, "y": y, "z": z, "w": w}}
        out.append((f"/uav/{name}/pose", {"timestamp": stamp, "frame_id": FRAME, "pose": pose}))
        plot = {"timestamp": stamp, "tracking_error": _num(log.tracking[i, k]),
                "formation_error": _num(log.formation[i - 1, k]) if i else None,
                "rotor_speed": [_num(r) for r in log.rotor[i, k]]}  # fmt: skip
        out.append((f"/uav/{name}/plot", plot))
    spheres = [
        _entity(f"slot/{name}", stamp, spheres=[{"pose": {**IDENTITY, "position": _xyz(s)},
                "size": {"x": SLOT_SIZE, "y": SLOT_SIZE, "z": SLOT_SIZE}, "color": _rgba(SLOT_RGBA)}])
        for name, s in zip(log.names[1:], log.slots[:, k], strict=True)
    ]  # fmt: skip
    out.append(("/slots", {"deletions": [], "entities": spheres}))
    return out


def _channels(writer, names) -> dict[str, int]:
    schemas = {s["title"]: writer.register_schema(name=s["title"], encoding="jsonschema",
               data=schema_text(s)) for s in (SCENE_UPDATE, POSE_IN_FRAME, UAV_PLOT)}  # fmt: skip
    topics = {"/scene": SCENE_UPDATE, "/slots": SCENE_UPDATE}
    for name in names:
        topics[f"/uav/{name}/pose"] = POSE_IN_FRAME
        topics[f"/uav/{name}/plot"] = UAV_PLOT
    return {
        topic: writer.register_channel(
            topic=topic, message_encoding="json", schema_id=schemas[schema["title"]]
        )
        for topic, schema in topics.items()
    }


def write_mcap(log, path: str | Path) -> Path:
    """Write the ``run_log.RunLog`` ``log`` to ``path``; returns the path."""
    from mcap.writer import CompressionType, Writer

    path = Path(path)
    times = np.rint(np.asarray(log.t, float) * 1e9).astype(np.int64)
    with atomic_path(path) as tmp, open(tmp, "wb") as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile="", library="uavform")
        channels = _channels(writer, log.names)
        sequence = 0

        def add(topic: str, message: dict, ns: int) -> None:
            nonlocal sequence
            data = json.dumps(message, allow_nan=False, separators=(",", ":")).encode()
            writer.add_message(channels[topic], log_time=ns, data=data, publish_time=ns,
                               sequence=sequence)  # fmt: skip
            sequence += 1

        add("/scene", scene_message(log), 0)
        for k, ns in enumerate(times.tolist()):
            for topic, message in _sample(log, k, ns):
                add(topic, message, ns)
        writer.finish()
    return path

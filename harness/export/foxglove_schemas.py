"""Foxglove's well-known message schemas, as the JSON schemas Foxglove publishes, for the MCAP log.

Foxglove picks the decoder (and the 3D panel's handling) of a JSON-encoded channel by the
schema's name, ``foxglove.PoseInFrame`` or ``foxglove.SceneUpdate``; the schema text documents
the fields. Written here rather than taken from a package: the maintained Python packages ship
them for other encodings only (``foxglove-schemas-protobuf``, ``-flatbuffer``; ``foxglove-sdk``
encodes them itself, and would add a native library to the extra for ~200 lines of text). The
texts follow the published JSON schemas field for field (their titles, types, the enums as ``oneOf`` consts); ``SceneEntity`` carries the primitives the log
writes (lines, spheres, triangle lists; a message that leaves the other arrays out reads them as empty).
``UAV_PLOT`` is this project's own: one UAV's errors and rotor speeds, for the Plot panel.
"""

from __future__ import annotations

import json

__all__ = ["POSE_IN_FRAME", "SCENE_UPDATE", "UAV_PLOT", "schema_text"]


def _obj(title: str, description: str, properties: dict) -> dict:
    return {"title": title, "description": description, "type": "object", "properties": properties}


def _num(description: str) -> dict:
    return {"type": "number", "description": description}


def _time(description: str, signed: bool = False) -> dict:
    sec = {"type": "integer"} if signed else {"type": "integer", "minimum": 0}
    nsec = {"type": "integer", "minimum": 0, "maximum": 999999999}
    title = "duration" if signed else "time"
    return {"type": "object", "title": title, "properties": {"sec": sec, "nsec": nsec},
            "description": description}  # fmt: skip


def _vector3(description: str, word: str = "length") -> dict:
    axes = {a: _num(f"{a} coordinate {word}") for a in "xyz"}
    title = "foxglove.Point3" if word == "position" else "foxglove.Vector3"
    return _obj(title, description, axes)


def _pose(description: str) -> dict:
    quat = {a: _num(f"{a} value") for a in "xyzw"}
    return _obj(
        "foxglove.Pose",
        description,
        {
            "position": _vector3("Point denoting position in 3D space"),
            "orientation": _obj(
                "foxglove.Quaternion", "Quaternion denoting orientation in 3D space", quat
            ),
        },
    )


def _color(description: str) -> dict:
    rgba = {"r": "Red", "g": "Green", "b": "Blue", "a": "Alpha"}
    return _obj("foxglove.Color", description,
                {k: _num(f"{v} value between 0 and 1") for k, v in rgba.items()})  # fmt: skip


def _array(items: dict, description: str) -> dict:
    return {"type": "array", "items": items, "description": description}


def _enum(title: str, description: str, values: list[tuple[str, int, str]]) -> dict:
    return {"title": title, "description": description,
            "oneOf": [{"title": n, "const": c, "description": d} for n, c, d in values]}  # fmt: skip


def _line() -> dict:
    kinds = [
        ("LINE_STRIP", 0, "Connected line segments: 0-1, 1-2, ..., (n-1)-n"),
        ("LINE_LOOP", 1, "Closed polygon: 0-1, 1-2, ..., (n-1)-n, n-0"),
        ("LINE_LIST", 2, "Individual line segments: 0-1, 2-3, 4-5, ..."),
    ]
    point = _vector3("A point representing a position in 3D space", "position")
    return _obj("foxglove.LinePrimitive", "A primitive representing a series of points connected by lines", {
        "type": _enum("foxglove.LineType", "Drawing primitive to use for lines", kinds),
        "pose": _pose("Origin of lines relative to reference frame"),
        "thickness": _num("Line thickness"),
        "scale_invariant": {"type": "boolean", "description": "Indicates whether `thickness` is a fixed size in screen pixels (true), or specified in world coordinates and scales with distance from the camera (false)"},
        "points": _array(point, "Points along the line"),
        "color": _color("Solid color to use for the whole line. One of `color` or `colors` must be provided."),
        "colors": _array(_color("A color in RGBA format"), "Per-point colors (if specified, must have the same length as `points`). One of `color` or `colors` must be provided."),
        "indices": _array({"type": "integer", "minimum": 0}, "Indices into the `points` and `colors` attribute arrays, which can be used to avoid duplicating attribute data."),
    })  # fmt: skip


def _sphere() -> dict:
    return _obj("foxglove.SpherePrimitive", "A primitive representing a sphere or ellipsoid", {
        "pose": _pose("Position of the center of the sphere and orientation of the sphere"),
        "size": _vector3("Size (diameter) of the sphere along each axis"),
        "color": _color("Color of the sphere"),
    })  # fmt: skip


def _triangles() -> dict:
    point = _vector3("A point representing a position in 3D space", "position")
    return _obj("foxglove.TriangleListPrimitive", "A primitive representing a set of triangles or a surface tiled by triangles", {
        "pose": _pose("Origin of triangles relative to reference frame"),
        "points": _array(point, "Vertices to use for triangles, interpreted as a list of triples (0-1-2, 3-4-5, ...)"),
        "color": _color("Solid color to use for the whole shape. One of `color` or `colors` must be provided."),
        "colors": _array(_color("A color in RGBA format"), "Per-vertex colors (if specified, must have the same length as `points`). One of `color` or `colors` must be provided."),
        "indices": _array({"type": "integer", "minimum": 0}, "Indices into the `points` and `colors` attribute arrays, which can be used to avoid duplicating attribute data."),
    })  # fmt: skip


def _entity() -> dict:
    pair = _obj("foxglove.KeyValuePair", "A key with its associated value",
                {"key": {"type": "string", "description": "Key"},
                 "value": {"type": "string", "description": "Value"}})  # fmt: skip
    return _obj("foxglove.SceneEntity", "A visual element in a 3D scene. An entity may be composed of multiple primitives which all share the same frame of reference.", {
        "timestamp": _time("Timestamp of the entity"),
        "frame_id": {"type": "string", "description": "Frame of reference"},
        "id": {"type": "string", "description": "Identifier for the entity. A entity will replace any prior entity on the same topic with the same `id`."},
        "lifetime": _time("Length of time (relative to `timestamp`) after which the entity should be automatically removed. Zero value indicates the entity should remain visible until it is replaced or deleted.", signed=True),
        "frame_locked": {"type": "boolean", "description": "Whether the entity should keep its location in the fixed frame (false) or follow the frame specified in `frame_id` as it moves relative to the fixed frame (true)"},
        "metadata": _array(pair, "Additional user-provided metadata associated with the entity. Keys must be unique."),
        "spheres": _array(_sphere(), "Sphere primitives"),
        "lines": _array(_line(), "Line primitives"),
        "triangles": _array(_triangles(), "Triangle list primitives"),
    })  # fmt: skip


def _deletion() -> dict:
    kinds = [
        (
            "MATCHING_ID",
            0,
            "Delete the existing entity on the same topic that has the provided `id`",
        ),
        ("ALL", 1, "Delete all existing entities on the same topic"),
    ]
    return _obj("foxglove.SceneEntityDeletion", "Command to remove previously published entities", {
        "timestamp": _time("Timestamp of the deletion. Only matching entities earlier than this timestamp will be deleted."),
        "type": _enum("foxglove.SceneEntityDeletionType", "Type of deletion action to perform", kinds),
        "id": {"type": "string", "description": "Identifier which must match if `type` is `MATCHING_ID`."},
    })  # fmt: skip


POSE_IN_FRAME = _obj("foxglove.PoseInFrame", "A timestamped pose for an object or reference frame in 3D space", {
    "timestamp": _time("Timestamp of pose"),
    "frame_id": {"type": "string", "description": "Frame of reference for pose position and orientation"},
    "pose": _pose("Pose in 3D space"),
})  # fmt: skip

SCENE_UPDATE = _obj("foxglove.SceneUpdate", "An update to the entities displayed in a 3D scene", {
    "deletions": _array(_deletion(), "Scene entities to delete"),
    "entities": _array(_entity(), "Scene entities to add or replace"),
})  # fmt: skip

UAV_PLOT = _obj("uavform.UavPlot", "One UAV's errors and rotor speeds at a flight log time", {
    "timestamp": _time("Flight log time"),
    "tracking_error": _num("m, |p - ref_p|: the distance from the reference the controller was fed"),
    "formation_error": {"type": ["number", "null"], "description": "m, |p_i - T*_i| from the wingman's rigid slot (null: the leader, or no position)"},
    "rotor_speed": _array({"type": ["number", "null"]}, "rad/s, each rotor (null: the model gives no thrust coefficient)"),
})  # fmt: skip


def schema_text(schema: dict) -> bytes:
    """The schema as the bytes of an MCAP schema record (encoding ``jsonschema``)."""
    return json.dumps(schema, separators=(",", ":")).encode()

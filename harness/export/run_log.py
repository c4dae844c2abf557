"""What the Rerun and MCAP logs of a run show, gathered once from its run folder.

``run_log(run)`` (``run`` from ``harness.run_folder.RunFolder.read``) gives a ``RunLog``:

- the scene: the terrain surface and each no-fly zone as triangle meshes, from
  ``terrain.export.to_trimesh`` of the run's world (two triangles per grid cell through the
  heightfield's nodes; a dome as its hemisphere and base disc, a cylinder closed), one colour
  each, split into parts by connectivity (the parts share no vertex);
- the planned paths (the plan's samples) and the flown ones (the logged MuJoCo positions);
- over the flight's log times: each UAV's pose (position, attitude as a unit quaternion of the
  logged ZYX roll, pitch, yaw, ``harness.render.track.quat_from_rpy``), its tracking error
  |p - ref_p| (the reference the controller was fed at that step), its rotor speeds, and each
  wingman's rigid slot and formation error |p_i - T*_i| as ``scoring.rigid.judge_flight`` scores
  them (the harness's own slots, from the flown leader, not the planner's targets).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["MeshPart", "RunLog", "run_log", "scene_meshes"]


@dataclass(frozen=True, eq=False)
class MeshPart:
    """One closed part of the scene."""

    name: str  # "terrain", or "zone<k>" (k: the zone's index in the world)
    kind: str  # "terrain", "dome" or "cylinder"
    vertices: np.ndarray  # (V, 3) m, world ENU
    faces: np.ndarray  # (F, 3) int, counter-clockwise seen from outside
    rgba: tuple[int, int, int, int]  # 0-255


@dataclass(frozen=True, eq=False)
class RunLog:
    """A run's scene, paths and time series, UAV axis first."""

    names: tuple[str, ...]  # (U,) the leader first
    t: np.ndarray  # (M,) s, the flight's log times
    p: np.ndarray  # (U, M, 3) m, flown positions, world ENU
    quat: np.ndarray  # (U, M, 4) 1, attitude x, y, z, w (body to world)
    tracking: np.ndarray  # (U, M) m, |p - ref_p|
    rotor: np.ndarray  # (U, M, 4) rad/s (NaN where the model gives no thrust coefficient)
    slots: np.ndarray  # (W, M, 3) m, each wingman's rigid slot (W = U - 1)
    formation: np.ndarray  # (W, M) m, |p_i - T*_i| (NaN where the wingman has no position)
    plan_t: np.ndarray  # (N,) s
    plan_p: np.ndarray  # (U, N, 3) m, planned positions
    meshes: tuple[MeshPart, ...]  # the terrain first, then the zones in the world's order


def scene_meshes(world) -> tuple[MeshPart, ...]:
    """The world's surface and zones as separate meshes (the module docstring)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from terrain.export import to_trimesh

    mesh = to_trimesh(world)
    vertices, faces = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    colors = np.asarray(mesh.visual.face_colors)
    n = len(vertices)
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]]])
    graph = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    # scipy labels the components in the order of their lowest vertex: the order of the parts
    count, label = connected_components(graph, directed=False)
    kinds = ["terrain", *(type(z).__name__.lower() for z in world.zones)]
    if count != len(kinds):
        raise RuntimeError(f"the world's mesh has {count} parts, expected {len(kinds)}")
    face_label = label[faces[:, 0]]
    parts = []
    for k, kind in enumerate(kinds):
        keep = np.flatnonzero(label == k)
        mine = np.flatnonzero(face_label == k)
        local = np.searchsorted(keep, faces[mine])
        rgba = tuple(int(c) for c in colors[mine[0]])
        name = "terrain" if k == 0 else f"zone{k - 1}"
        parts.append(MeshPart(name, kind, vertices[keep], local, rgba))  # type: ignore[arg-type]
    return tuple(parts)


def run_log(run) -> RunLog:
    """The ``RunLog`` of a read run folder."""
    from harness.render.track import quat_from_rpy
    from scoring.rigid import judge_flight

    plan, flight = run.plan, run.flight
    judged = judge_flight(run.scenario, run.setup.world, plan, flight)
    p = np.asarray(flight.p, float)
    wxyz = quat_from_rpy(np.asarray(flight.rpy, float))
    return RunLog(
        names=tuple(flight.names),
        t=np.asarray(flight.t, float),
        p=p,
        quat=np.concatenate([wxyz[..., 1:], wxyz[..., :1]], axis=-1),
        tracking=np.linalg.norm(p - np.asarray(flight.ref_p, float), axis=-1),
        rotor=np.asarray(flight.rotor_speed, float),
        slots=np.asarray(judged.slots, float),
        formation=np.asarray(judged.distance, float),
        plan_t=np.asarray(plan.t, float),
        plan_p=np.asarray(plan.p, float),
        meshes=scene_meshes(run.setup.world),
    )

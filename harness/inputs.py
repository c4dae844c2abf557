"""The checks of a scenario's inputs that ``harness.setup.load_setup`` (the one loader) runs.

``check_files``: the files it names, unread (a DEM's ``.npy`` header: real numbers, 2-D, at
most ``[caps] terrain_cells``; a quadrotor MJCF: a regular file of a sane size);
``check_formation``: the slots apart by the separation, inside the box's reach;
``check_points``: on the built world, every start and the target inside the ``[world]`` box, at
least ``clearance`` above the terrain, outside every zone and the repulsion band. Each raises
``ScenarioError`` naming its key.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

import numpy as np

from contract.errors import ScenarioError
from contract.scenario import Scenario
from contract.slots import slot_offsets as formation_slots

__all__ = ["check_files", "check_formation", "check_points"]

MAX_MODEL_BYTES = 16 * 1024 * 1024  # an MJCF quadrotor larger than this is not a quadrotor


def _refuse_special(path: Path, key: str) -> os.stat_result | None:
    """The file's stat, None if it does not exist; a folder, FIFO or device is refused."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return None
    except OSError as err:
        raise ScenarioError(f"cannot read {str(path)!r}: {err.strerror}", key=key) from None
    if stat.S_ISDIR(st.st_mode):
        raise ScenarioError(f"{str(path)!r} is a folder, not a file", key=key)
    if not stat.S_ISREG(st.st_mode):
        raise ScenarioError(
            f"{str(path)!r} is not a regular file (a device, FIFO or socket)", key=key
        )
    return st


def check_files(s: Scenario) -> None:
    """The files the scenario names, checked without loading them."""
    if s.terrain.kind == "file" and s.terrain.path is not None:
        key = "[terrain] path"
        path = s.resolve(s.terrain.path)
        st = _refuse_special(path, key)
        if st is None:
            raise ScenarioError(f"no such file {str(path)!r}", key=key)
        try:
            with open(path, "rb") as fh:
                is_npy = fh.read(6) == b"\x93NUMPY"
        except OSError as err:
            raise ScenarioError(f"cannot read {str(path)!r}: {err.strerror}", key=key) from None
        if is_npy or path.suffix.lower() == ".npy":
            check_npy_header(path, st.st_size, s.caps.terrain_cells, key)
    quad = s.flight.quadrotor
    key = "[flight] quadrotor"
    path = s.resolve(quad)
    st = _refuse_special(path, key)
    if st is None and (quad.lower().endswith(".xml") or "/" in quad):
        raise ScenarioError(f"no such file {str(path)!r}", key=key)
    if st is not None and st.st_size > MAX_MODEL_BYTES:
        raise ScenarioError(
            f"{str(path)!r} is {st.st_size} bytes, larger than the {MAX_MODEL_BYTES} bytes "
            "an MJCF quadrotor may be",
            key=key,
        )


def check_npy_header(path: Path, size: int, max_cells: int, key: str) -> None:
    """A ``.npy`` DEM from its header alone: real numbers, 2-D, at most ``max_cells``, whole.

    The array is never unpickled (``np.load(allow_pickle=False)``) and is not loaded here.
    """
    fmt = np.lib.format
    name = repr(str(path))
    try:
        with open(path, "rb") as fh:
            version = fmt.read_magic(fh)
            read = fmt.read_array_header_1_0 if version == (1, 0) else fmt.read_array_header_2_0
            shape, _, dtype = read(fh, max_header_size=10_000)
            offset = fh.tell()
    except (ValueError, OSError, SyntaxError, TypeError):
        raise ScenarioError(
            f"{name} is not a .npy array (no valid NumPy header)", key=key
        ) from None
    if dtype.hasobject:
        raise ScenarioError(
            f"{name} holds Python objects, not heights (uavform never loads pickled data)", key=key
        )
    if dtype.kind not in "fiu":
        raise ScenarioError(
            f"{name} holds {dtype} values: heights must be real numbers (float or integer)",
            key=key,
        )
    if len(shape) != 2 or min(shape) < 2:
        raise ScenarioError(
            f"{name} must hold a 2-D array of at least 2 x 2 heights (its shape is {shape})",
            key=key,
        )
    cells = shape[0] * shape[1]
    if cells > max_cells:
        raise ScenarioError(
            f"{name} declares {shape[0]} x {shape[1]} = {cells:.3g} heights, above the cap of "
            f"{max_cells:.3g} (raise [caps] terrain_cells to load it on purpose)",
            key=key,
        )
    if size < offset + cells * dtype.itemsize:
        raise ScenarioError(
            f"{name} is truncated: its header declares {cells * dtype.itemsize} bytes of data, "
            f"the file holds {size - offset}",
            key=key,
        )


def check_formation(s: Scenario) -> None:
    """Slots that can exist: apart from the leader and each other by the separation, and no
    farther from the leader than the box's diagonal."""
    n_wing = len(s.uav) - 1
    if n_wing < 1:
        return
    key = "[formation] slots" if s.formation.shape == "custom" else "[formation] spacing"
    slot = formation_slots(s.formation, n_wing)
    sep = s.limits.separation
    reach = float(np.linalg.norm(np.subtract(s.world.hi, s.world.lo)))
    with np.errstate(over="ignore", invalid="ignore"):
        scale = max(float(np.max(np.abs(slot))), 1.0)  # scaled: 1e300 m does not overflow
        far = np.linalg.norm(slot / scale, axis=1) * scale
        gaps = np.linalg.norm(slot[:, None, :] - slot[None, :, :], axis=-1)
    for i in range(n_wing):
        if not far[i] <= reach:
            raise ScenarioError(
                f"slot {i + 1} is {far[i]:.3g} m from the leader, farther than the [world] box's "
                f"diagonal ({reach:.3g} m)",
                key=key,
            )
        if far[i] <= sep:
            raise ScenarioError(
                f"slot {i + 1} is {far[i]:.3g} m from the leader, inside the separation of "
                f"{sep:g} m ([limits] separation)",
                key=key,
            )
    i, j = np.triu_indices(n_wing, k=1)
    close = np.flatnonzero(gaps[i, j] <= sep)
    if close.size:
        a, b = int(i[close[0]]), int(j[close[0]])
        raise ScenarioError(
            f"slots {a + 1} and {b + 1} are {gaps[a, b]:.3g} m apart, inside the separation of "
            f"{sep:g} m ([limits] separation)",
            key=key,
        )


def check_points(s: Scenario, world) -> None:
    """Every start and the target: inside the box, above terrain + clearance, outside the zones
    (``world``: the scenario's ``terrain.world.World``)."""
    lo, hi = np.array(s.world.lo), np.array(s.world.hi)
    points = [(f"[[uav]] #{i + 1} start", np.array(u.start)) for i, u in enumerate(s.uav)]
    points.append(("[target] position", np.array(s.target.position)))
    pts = np.array([p for _, p in points])
    with np.errstate(all="ignore"):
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
    check_target_band(s, above[-1] - s.terrain.clearance, inside[:, -1])


def check_target_band(s: Scenario, gap_terrain: float, gap_zones: np.ndarray) -> None:
    """The target outside the planner's obstacle repulsion band (``[planner] d_safe``, scaled,
    ``contract.planning.scale_of``): inside it the leader would come to rest short of it. Not
    checked under the ``goal_aware`` remedy, whose repulsion fades at the target."""
    from contract.planning import scale_of

    if s.planner.active.goal_aware:
        return

    band = s.planner.d_safe * scale_of(s.planner, s.limits)
    p = s.target.position
    where = f"({p[0]:g}, {p[1]:g}, {p[2]:g})"
    if gap_terrain < band:
        raise ScenarioError(
            f"{where} is {gap_terrain:.1f} m above terrain + clearance, inside the obstacles' "
            f"repulsion band ([planner] d_safe = {band:g} m): the leader would stop short of it",
            key="[target] position",
        )
    for zi, gap in enumerate(np.atleast_1d(gap_zones)):
        if gap < band:
            raise ScenarioError(
                f"{where} is {gap:.1f} m from zone #{zi + 1}, inside the obstacles' repulsion "
                f"band ([planner] d_safe = {band:g} m): the leader would stop short of it",
                key="[target] position",
            )

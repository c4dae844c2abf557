"""The heights a DEM may hold: finite, and on the Earth's surface.

``check_relief(z, what)`` refuses, with one line naming the file and ``[terrain] path``, a DEM
(a ``.npy`` or a raster's window, nodata filled) holding a height that is not finite or lies
outside ``RELIEF_LOW`` ... ``RELIEF_HIGH``. It runs on the values as read, before the surface
is built, so that no later step (the resampling, the nearest-point search's table, the
planner) meets an overflow: a cell of 1e308 m is refused here, by position and value.
"""

from __future__ import annotations

import numpy as np

from contract.errors import ScenarioError
from contract.ranges import SURFACE_HIGH, SURFACE_LOW

__all__ = ["RELIEF_HIGH", "RELIEF_LOW", "check_relief"]

# m: the Earth's surface (contract.ranges: the deepest ocean floor to the highest summit)
RELIEF_LOW, RELIEF_HIGH = SURFACE_LOW, SURFACE_HIGH
KEY = "[terrain] path"


def check_relief(z: np.ndarray, what: str, key: str = KEY) -> np.ndarray:
    """``z`` (rows, cols) as float heights, if each is finite and within the Earth's relief;
    else ``ScenarioError`` naming the first bad cell (row, column) and its value. ``what``
    names the file in the message (e.g. its quoted path)."""
    with np.errstate(over="ignore", invalid="ignore"):
        heights = np.asarray(z).astype(float)  # a longdouble beyond float's range: inf
        bad = ~((heights >= RELIEF_LOW) & (heights <= RELIEF_HIGH))  # NaN is bad too
    if bad.any():
        row, col = (int(i) for i in np.argwhere(bad)[0])
        raise ScenarioError(
            f"{what} holds a height of {heights[row, col]:.6g} m at row {row}, column {col} "
            f"({int(bad.sum())} of {bad.size} cells): heights must be finite and within the "
            f"Earth's relief, {RELIEF_LOW:g} to {RELIEF_HIGH:g} m",
            key=key,
        )
    return heights

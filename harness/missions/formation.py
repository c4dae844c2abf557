"""The formation of a generated mission: its shape drawn, its extents, its bound.

The extents come from the contract's slots (``contract.slots.slot_offsets``, the ones the
planner steers to and the scorer judges), never from the drawn numbers:

- ``cross_radius`` (m): the largest distance of a slot from the leader across the direction
  of flight, max_i |(y_i, z_i)|: the radius of the tube the formation sweeps along a straight
  path, and the half-width of its corridor;
- ``width`` (m) = 2 ``cross_radius``: the formation's width (the gates are 1.3-3 of it);
- ``reach`` (m): the largest slot distance from the leader, max_i |S_i|;
- ``least`` (m): the least distance between two UAVs of the formation (leader included);
- ``spacing`` (m): ``[formation] spacing`` of a herringbone, ``least`` of custom slots;
- ``bound`` (m) = min(8 m, 4 % of ``spacing``): the formation error the issue's pass criterion
  allows, written as ``[bounds] formation_error_max`` (planned and flown alike).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from contract.planning import FormationSpec
from contract.slots import cross_radius, slot_offsets

__all__ = ["SHAPES", "Extent", "draw_shape", "extent_of", "placed"]

BOUND_CAP = 8.0  # m, the paper's formation claim with terrain and zones (Fig. 18)
BOUND_SHARE = 0.04  # of the spacing: the pass criterion
SHAPES = ("herringbone", "wedge", "line", "custom")
CUSTOM_TRIES = 2000  # draws of a custom slot before its least distance is given up on


@dataclass(frozen=True)
class Extent:
    """The extents of a formation (see the module's text), all in metres."""

    slots: np.ndarray  # (W, 3) m, the slot frame's offsets (x forward, y left, z up)
    cross_radius: float  # m
    reach: float  # m
    least: float  # m
    spacing: float  # m

    @property
    def width(self) -> float:
        return 2.0 * self.cross_radius

    @property
    def bound(self) -> float:
        return min(BOUND_CAP, BOUND_SHARE * self.spacing)


def extent_of(formation: dict, n_wingmen: int) -> Extent:
    """The extents of a ``[formation]`` table (a dict as in the file) for ``n_wingmen``."""
    spec = FormationSpec(
        shape=formation.get("shape", "herringbone"),
        spacing=float(formation.get("spacing", 200.0)),
        angle_deg=float(formation.get("angle_deg", 120.0)),
        slots=None if formation.get("slots") is None else tuple(map(tuple, formation["slots"])),
    )
    slots = slot_offsets(spec, n_wingmen)
    everyone = np.vstack([np.zeros(3), slots])
    gaps = np.linalg.norm(everyone[:, None] - everyone[None], axis=-1)
    least = float(gaps[np.triu_indices(len(everyone), k=1)].min()) if n_wingmen else math.inf
    return Extent(
        slots=slots,
        cross_radius=cross_radius(slots),
        reach=float(np.max(np.linalg.norm(slots, axis=1), initial=0.0)),
        least=least,
        spacing=float(spec.spacing) if spec.shape == "herringbone" else least,
    )


def placed(leader, heading: float, slots: np.ndarray) -> np.ndarray:
    """(W, 3) m, the slots around ``leader`` (3,) m with the frame's x along ``heading`` (rad,
    counter-clockwise from east), level."""
    c, s = math.cos(heading), math.sin(heading)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return np.asarray(leader, float) + slots @ rot.T


def draw_shape(rng: np.random.Generator, shape: str, n_wingmen: int, spacing: float) -> dict:
    """A ``[formation]`` table of ``shape`` with ``n_wingmen`` wingmen ``spacing`` m apart.

    "herringbone": the paper's V, arms 90-140 deg apart. The others are custom slots:
    "wedge": rows behind the leader (row r holds r + 1 UAVs ``spacing`` apart, the rows
    ``spacing`` cos 30 deg apart: a filled triangle); "line": abreast of the leader, alternating
    right and left; "custom": slots drawn in a box behind and beside the leader, at least
    ``spacing`` from each other and the leader, some of them up to a tenth of it above or below.
    """
    if shape == "herringbone":
        angle = round(float(rng.uniform(90.0, 140.0)), 1)
        return {"shape": "herringbone", "spacing": spacing, "angle_deg": angle}
    if shape == "wedge":
        slots = _wedge(n_wingmen, spacing)
    elif shape == "line":
        j = np.arange(1, n_wingmen + 1)
        side = np.where(j % 2 == 1, -1.0, 1.0)
        slots = np.stack([0.0 * j, side * np.ceil(j / 2) * spacing, 0.0 * j], axis=-1)
    else:
        slots = _custom(rng, n_wingmen, spacing)
    rounded = [[round(float(v), 1) + 0.0 for v in row] for row in slots]
    return {"shape": "custom", "slots": rounded}


def _wedge(n_wingmen: int, spacing: float) -> np.ndarray:
    out, row = [], 1
    while len(out) < n_wingmen:
        for k in range(row + 1):
            out.append([-row * spacing * math.cos(math.radians(30.0)), (k - row / 2) * spacing, 0])
        row += 1
    return np.array(out[:n_wingmen], float)


def _custom(rng: np.random.Generator, n_wingmen: int, spacing: float) -> np.ndarray:
    half = spacing * (1.0 + 0.5 * math.sqrt(n_wingmen))  # the box the slots are drawn in
    points = [np.zeros(3)]
    for _ in range(CUSTOM_TRIES):
        p = np.array(
            [
                rng.uniform(-2.0 * half, 0.25 * half),
                rng.uniform(-half, half),
                rng.uniform(-0.1, 0.1) * spacing,
            ]
        )
        if min(np.linalg.norm(p - q) for q in points) >= spacing:
            points.append(p)
            if len(points) == n_wingmen + 1:
                return np.array(points[1:])
    raise RuntimeError(f"no {n_wingmen} custom slots {spacing:g} m apart in {CUSTOM_TRIES} draws")

"""The formation's slots S_i, as ``[formation]`` defines them (Chen et al. 2014, Eqs. 5-8).

One definition, read by the planner (to steer) and by the harness (to judge): it is the
contract's geometry, not anything a planner decides. Frame of the slots (the virtual velocity
rigid body, Eqs. 5-7): x forward along the leader's velocity, y left (horizontal), z up.

Herringbone (Fig. 2): wingmen alternate between the arms, wingman 1 on the right arm, wingman 2
on the left, 3 right, 4 left, ...; the j-th on an arm sits j * spacing from the leader along that
arm, the arms angle_deg apart and symmetric about the backward axis.
"""

from __future__ import annotations

import math

import numpy as np

from .planning import FormationSpec


def slot_offsets(spec: FormationSpec, n_wingmen: int) -> np.ndarray:
    """(W, 3) m, the slot of each wingman in the slot frame (x forward, y left, z up)."""
    if spec.shape == "custom":
        if spec.slots is None or len(spec.slots) != n_wingmen:
            raise ValueError(
                f"custom formation needs {n_wingmen} slots (got "
                f"{0 if spec.slots is None else len(spec.slots)})"
            )
        return np.array(spec.slots, dtype=float).reshape(n_wingmen, 3)
    half = math.radians(spec.angle_deg) / 2.0
    m = np.arange(1, n_wingmen + 1)
    along = np.ceil(m / 2.0) * spec.spacing
    side = np.where(m % 2 == 1, -1.0, 1.0)  # odd: right arm (-y), even: left arm (+y)
    return np.stack([-along * math.cos(half), side * along * math.sin(half), 0.0 * m], axis=-1)


def cross_radius(slots: np.ndarray) -> float:
    """m, the formation's cross radius: the largest distance of a slot (W, 3) in the slot frame
    from the leader across the flight direction, max |(y, z)| (0 with no slot)."""
    slots = np.asarray(slots, float).reshape(-1, 3)
    return float(np.max(np.hypot(slots[:, 1], slots[:, 2]), initial=0.0))

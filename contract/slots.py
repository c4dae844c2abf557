"""The formation's slots S_i, as ``[formation]`` defines them (Chen et al. 2014, Eqs. 5-8).

One definition, read by the planner (to steer) and by the harness (to judge): it is the
contract's geometry, not anything a planner decides. Frame of the slots (the virtual velocity
rigid body, Eqs. 5-7): x forward along the leader's velocity, y left (horizontal), z up.

The frame the scorer judges in (``scoring.rigid``), and a planner that wants its slots exactly
where they are judged (the ``virtual_structure`` baseline) steers by: ``frame_directions`` (x
along the leader's velocity at ``FRAME_SPEED`` or more, its last such direction below, the
start-to-target direction before it first moves), ``frame_rotations`` (R(psi, theta) of Eqs.
5-7, no roll) and ``rigid_slots`` (Eq. 8: T*_i = p_L + R S_i).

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


FRAME_SPEED = 1.0  # m/s: at or above this, the slot frame follows the leader's velocity


def initial_direction(start, target) -> np.ndarray:
    """(3,) the unit direction from the leader's start to the target ((1, 0, 0) where they meet):
    the frame's x axis before the leader first moves at FRAME_SPEED."""
    d = np.asarray(target, float) - np.asarray(start, float)
    norm = float(np.linalg.norm(d))
    return d / norm if norm > 0 else np.array([1.0, 0.0, 0.0])


def frame_directions(v_lead: np.ndarray, initial: np.ndarray) -> np.ndarray:
    """(N, 3) unit x axes of the slot frame for the leader's velocity (N, 3): along it at
    FRAME_SPEED or more, else its last such direction, before any the unit ``initial`` (3,)."""
    v = np.asarray(v_lead, float)
    speed = np.linalg.norm(v, axis=-1)
    moving = speed >= FRAME_SPEED
    last = np.maximum.accumulate(np.where(moving, np.arange(len(v)), -1))
    unit = v / np.where(moving, speed, 1.0)[:, None]
    return np.where((last >= 0)[:, None], unit[np.maximum(last, 0)], initial)


def frame_rotations(directions: np.ndarray) -> np.ndarray:
    """(N, 3, 3) R(psi, theta) of Eqs. 5-7 for unit directions (N, 3); columns x along the
    direction, y horizontal left, z completing (no roll)."""
    d = np.asarray(directions, float).reshape(-1, 3)
    psi = np.arctan2(d[:, 1], d[:, 0])
    theta = np.arctan2(d[:, 2], np.hypot(d[:, 0], d[:, 1]))
    cp, sp, ct, st = np.cos(psi), np.sin(psi), np.cos(theta), np.sin(theta)
    x = np.stack([ct * cp, ct * sp, st], -1)
    y = np.stack([-sp, cp, np.zeros_like(cp)], -1)
    z = np.stack([-st * cp, -st * sp, ct], -1)
    return np.stack([x, y, z], axis=-1)


def rigid_slots(p_lead: np.ndarray, rotations: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(W, N, 3) m, Eq. 8's T*_i = p_L + R S_i for leader positions (N, 3), R (N, 3, 3) and the
    slots (W, 3)."""
    return np.asarray(p_lead, float)[None] + np.einsum("nij,wj->wni", rotations, offsets)

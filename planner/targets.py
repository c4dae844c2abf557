"""Where the wingmen are steered when their virtual targets fall in an obstacle (Remark 1).

Chen et al. 2014, Remark 1: a virtual target T*_i = p_lead + R S_i can fall inside a zone or under the
terrain; the paper lets repulsion fight attraction there. We move the target instead, always
continuously (so its finite-difference velocity and acceleration, the wingman's feed-forward,
stay bounded), and flag the wingman as under influence while its target is moved:

- weather cylinders (tall walls): the arm of the V that would cut into one is *folded back*
  toward the leader's wake, about the leader's vertical axis (``fold_arms``), like a goose
  closing a wing: the wingmen keep their distances to the leader along the arm and pass the
  cylinder in a narrower V; the fold angle follows with bounded rate and acceleration.
- radar domes: the target is pushed radially out of the dome (``ZoneSolids.push_out_of_domes``)
  which, over a dome, mostly lifts it (folding would not help against a dome the leader flies
  over).
- terrain: the target is lifted to terrain + clearance + margin.
- the box: each coordinate is brought inside the box less its margin.

The last three use ``soft_floor`` (a C1 max). Frame: world ENU, metres.

The placement runs in the compiled planner: ``planner.kernel_geometry.band_targets`` (without
``fold_arms``: only slots within d_safe of an obstacle move), ``planner.kernel_fold`` (the
fold and ``place_targets``), with their constants (SOFT_WIDTH, BOX_SOFT_WIDTH, MOVED_TOL,
FOLD_STEPS, FOLD_SAMPLES, LEADER_GAP_SHARE). Here: the arms of the V, found once.
"""

from __future__ import annotations

import numpy as np


def arms(slot: np.ndarray) -> list[np.ndarray]:
    """Groups of wingmen whose slots lie on one ray from the leader (an arm of the V), each
    sorted from the leader outward (a lone slot is an arm of one). slot (W, 3)."""
    norm = np.maximum(np.linalg.norm(slot, axis=1), 1e-9)
    unit = slot / norm[:, None]
    groups: list[list[int]] = []
    for i in np.argsort(norm, kind="stable"):
        for g in groups:
            if np.linalg.norm(unit[g[0]] - unit[i]) < 1e-6:
                g.append(int(i))
                break
        else:
            groups.append([int(i)])
    return [np.array(g) for g in groups]


def arm_angles(slot: np.ndarray, groups: list[np.ndarray]) -> np.ndarray:
    """(A,) rad, each arm's horizontal angle from the backward axis (0 straight behind)."""
    out = slot[[g[-1] for g in groups]]
    return np.arctan2(np.abs(out[:, 1]), -out[:, 0])

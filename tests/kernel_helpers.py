"""Arguments the planner kernel's unit tests share."""

import numpy as np


def far_pairs(n_uav: int) -> np.ndarray:
    """(U, U, 2) ``slot_equilibrium`` table for ``kernel._forces`` (``kernel._slot_pairs``):
    every pair designed a million metres apart, the repulsion there 0, so the remedy leaves the
    paper's field as it is."""
    out = np.zeros((n_uav, n_uav, 2))
    out[..., 0] = 1.0e6
    return out

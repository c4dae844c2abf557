"""Arguments the planner kernel's unit tests share."""

import numpy as np


def FAR_SLOTS(n_uav: int) -> np.ndarray:
    """(W, 3) slots for ``kernel._forces``, a million metres apart: no designed distance falls
    inside the UAVs' repulsion range, so ``slot_equilibrium`` leaves the paper's field as it is."""
    w = max(n_uav - 1, 1)
    return np.stack([1.0e6 * np.arange(1, w + 1), np.zeros(w), np.zeros(w)], axis=1)

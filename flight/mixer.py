"""The rotor mixer: Eq. 28 inverted, with rotor saturation.

Eq. 28 (plus configuration, rotor thrust T_i = b w_i^2) in matrix form is

    [uc1, tau_x, tau_y, tau_z] = A @ T,    A = [[1, 1, 1, 1], [0, l, 0, -l], [l, 0, -l, 0],
                                                [d/b, -d/b, d/b, -d/b]]

(tau_x = l uc2, tau_y = l uc3, tau_z = uc4 of the paper). ``A`` is not hard-coded here: it is
read from the compiled model of the quadrotor (``mjcf.quadrotor.Airframe.allocation``), so the
same mixer serves os4, os4_x and a user's MJCF, in units of each actuator's ctrl.

Saturation: each rotor's ctrl is clipped to its range (rotor speed limits). Clipping is the
simplest policy and the one the paper implies; with the thrust-to-weight of 2.5 of the built-in
models it binds only in violent transients.
"""

from __future__ import annotations

import numpy as np

__all__ = ["allocate", "mix", "rotor_speed_from_thrust"]


def mix(
    wrench: np.ndarray,
    inverse: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    *,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Rotor ctrl from the wanted thrust and torques, clipped to the rotor limits.

    wrench: (U, 4) [uc1 N, tau_x N m, tau_y N m, tau_z N m] in the body frame.
    inverse: (4, 4) inverse of the allocation. lo, hi: (4,) ctrl limits.
    out: (U, 4) where to write (e.g. a view of ``MjData.ctrl``); returned.
    A NaN in a row stays NaN in that row (the caller detects it; clipping must not hide it).
    """
    out = np.matmul(wrench, inverse.T, out=out)
    np.maximum(out, lo, out=out)
    np.minimum(out, hi, out=out)
    return out


def allocate(ctrl: np.ndarray, allocation: np.ndarray) -> np.ndarray:
    """(U, 4) wrench [uc1, tau_x, tau_y, tau_z] produced by (U, 4) ctrl (Eq. 28 forward)."""
    return np.asarray(ctrl) @ allocation.T


def rotor_speed_from_thrust(thrust: np.ndarray, b: float) -> np.ndarray:
    """rad/s, w = sqrt(T / b) for rotor thrust T in N (negative thrust reads as 0)."""
    return np.sqrt(np.maximum(thrust, 0.0) / b)

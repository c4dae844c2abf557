"""The artificial potential fields of Chen et al. 2014 (Sec. 2.1, 3.3).

Repulsion, phi(d) = k exp(-l d^2), force magnitude |F| = 2 k l |d| exp(-l d^2) along the
outward normal of the nearest obstacle point, acting only for gaps d < d_safe. Its peak is at
A = 1/sqrt(2 l). Below A the paper's field weakens (it is zero at d = 0, and inside an obstacle,
d < 0, it grows again with |d|, still outward: Remark 1's "repulsion wins inside"). That is the
field of ``method = "paper"``; the ``repulsion_cap`` remedy holds it at its peak value below A
(``repulsion_magnitude(cap=True)``), so that closer is never weaker, and coincident UAVs are
still pushed apart; the planner's hard constraints keep the UAVs out of the obstacles anyway.

Gaps: to a zone, the signed distance to its surface; to the terrain, the distance to the
surface minus the clearance (the field stands on terrain + clearance); between two UAVs, their
distance minus ``limits.separation`` (so the field keeps them apart by more than the
separation, Sec. 3.3). The inter-UAV field acts on the wingmen only: the leader ignores them.

Attraction: 2 k_att (T - p) within d_att of the target, of constant magnitude 2 k_att d_att
(conic) outside it. The paper prints only the quadratic form, which at kilometres from the
target would dwarf every other force; the quadratic-plus-conic combination is our choice.
It is written here as q = G e_sat with G = -2 k_att I and e_sat the error saturated at d_att,
the form the Riccati model of ``planner.riccati`` uses (Eq. 11).
"""

from __future__ import annotations

import numpy as np

_EPS = 1e-9


def repulsion_magnitude(
    gap: np.ndarray, k: float, l: float, d_safe: float, *, cap: bool = True
) -> np.ndarray:
    """|F| (m/s^2) of the exponential repulsion at gaps ``gap`` (...,) m.

    2 k l |d| exp(-l d^2) for d < d_safe, 0 beyond; with ``cap`` (the remedy) its peak value
    for d < A instead.
    """
    if cap:
        a = 1.0 / np.sqrt(2.0 * l)
        d = np.clip(gap, a, max(d_safe, a))
    else:
        d = np.minimum(np.abs(gap), max(d_safe, 0.0))  # beyond d_safe it is 0 anyway (no inf)
    mag = 2.0 * k * l * d * np.exp(-l * d * d)
    return np.where(gap < d_safe, mag, 0.0)


def repulsion_slope(
    gap: np.ndarray, k: float, l: float, d_safe: float, *, cap: bool = True
) -> np.ndarray:
    """d|F|/d(gap) (1/s^2) of ``repulsion_magnitude`` at gaps (...,) m (0 where it is flat)."""
    a = 1.0 / np.sqrt(2.0 * l)
    d = np.minimum(np.abs(gap), max(d_safe, a))
    slope = np.sign(gap) * 2.0 * k * l * (1.0 - 2.0 * l * d * d) * np.exp(-l * d * d)
    inside = gap < d_safe
    if cap:
        inside &= gap > a
    return np.where(inside, slope, 0.0)


def obstacle_repulsion(
    gaps: np.ndarray, normals: np.ndarray, k: float, l: float, d_safe: float, *, cap: bool = True
) -> np.ndarray:
    """Sum over obstacles of the repulsion along each obstacle's outward normal.

    gaps (K, P) m, normals (K, P, 3) unit outward. Returns (P, 3) m/s^2.
    """
    mag = repulsion_magnitude(gaps, k, l, d_safe, cap=cap)
    return np.einsum("kp,kpi->pi", mag, normals)


def uav_repulsion(
    p: np.ndarray,
    *,
    separation: float,
    k: float,
    l: float,
    d_safe: float,
    fallback: np.ndarray,
    cap: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """The inter-UAV repulsion (Sec. 3.3): on every wingman, from every other UAV.

    p (U, 3) m, row 0 the leader. ``fallback`` (U, 3): a direction to push UAV i along when it
    coincides with another (the direction toward its own target, say); where that is zero too,
    a fixed direction by index. Returns the force (U, 3) m/s^2 (row 0 is zero) and the
    distance of each UAV to its nearest other UAV (U,) m (inf for a single UAV).
    """
    n = p.shape[0]
    if n < 2:
        return np.zeros_like(p), np.full(n, np.inf)
    diff = p[:, None, :] - p[None, :, :]  # (U, U, 3), from j to i
    dist = np.linalg.norm(diff, axis=-1)
    np.fill_diagonal(dist, np.inf)
    gap = dist - separation
    mag = repulsion_magnitude(gap, k, l, d_safe, cap=cap)  # (U, U)
    np.fill_diagonal(mag, 0.0)
    mag[0, :] = 0.0  # the leader ignores the wingmen
    close = dist < 1e-6
    unit = np.where(close[..., None], 0.0, diff / np.where(close, 1.0, dist)[..., None])
    if close.any():
        # Coincident pair (Table 1's lead and wingman 3): push i along its fallback, j the other
        # way; a degenerate fallback is replaced by a fixed direction per index (no NaN).
        fb = _unit_or_default(fallback)
        sign = np.where(np.arange(n)[:, None] > np.arange(n)[None, :], 1.0, -1.0)
        unit = np.where(close[..., None], sign[..., None] * fb[:, None, :], unit)
        # The leader does not move aside: its partner takes the whole fallback direction.
        unit[:, 0, :] = np.where(close[:, 0, None], fb, unit[:, 0, :])
    force = np.einsum("ij,ijk->ik", mag, unit)
    return force, dist.min(axis=1)


def _unit_or_default(v: np.ndarray) -> np.ndarray:
    """Rows of v normalised; zero rows replaced by a fixed horizontal direction per index."""
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    idx = np.arange(v.shape[0])
    angle = idx * 2.399963229728653  # golden angle: distinct directions for each index
    default = np.stack([np.cos(angle), np.sin(angle), np.zeros_like(angle)], axis=-1)
    return np.where(norm > _EPS, v / np.maximum(norm, _EPS), default)


def saturate(e: np.ndarray, radius: float) -> np.ndarray:
    """e (..., 3) scaled down to norm ``radius`` where longer (the conic region)."""
    norm = np.linalg.norm(e, axis=-1, keepdims=True)
    return e * np.minimum(1.0, radius / np.maximum(norm, _EPS))


def attraction(e: np.ndarray, k_att: float, d_att: float) -> np.ndarray:
    """The attraction for errors e = p - T (..., 3) m: -2 k_att e_sat. Returns (..., 3) m/s^2."""
    return -2.0 * k_att * saturate(e, d_att)

"""Stalls: a plan that stops making progress short of the target, judged on its positions alone.

Progress over a window [t_s, t_s + ``[bounds] stall_time``] is either of:

- the leader's least-so-far distance to go, L*(t) = min over t' <= t of D(p_L(t')), falls by at least ``[bounds] arrival_within`` (the arrival tolerance: a
  leader that moves less than that toward the target has not moved toward it); D is the
  length of the shortest way to the target round the terrain and the zones
  (``scoring.geodesic``, from the scenario alone), so a detour round a wall is progress;
- some wingman's least-so-far distance to its rigid Eq. 8 slot (``scoring.rigid``'s judgement
  distance, every sample, no exclusions) falls by at least ``[bounds] formed_within`` (the
  forming tolerance).

The plan **stalls** at the first sample t_s whose window lies within the plan (its end, the
first sample at or after t_s + stall_time, is a sample of the plan), shows neither, and in
which the leader is never within ``arrival_within`` of the target. The stall lasts until
progress resumes (the first later sample at which L* has fallen by ``arrival_within`` below
L*(t_s), some wingman's by ``formed_within`` below its own at t_s, or the leader is within
``arrival_within`` of the target) or, failing that, to the plan's last sample.

Least-so-far distances make back-and-forth motion no progress, and a leader hovering while its
wingmen close in on their slots no stall (they progress). A plan that stops less than
stall_time before its end has no full window: no stall (its arrival row judges it).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Stall", "find_stall", "least_so_far"]

TIME_EPS = 1e-9  # s, float slack when a window's end is compared with the sample times


@dataclass(frozen=True)
class Stall:
    """The plan's first stall (module doc)."""

    time: float  # s, t_s: the plan time it starts at
    position: tuple[float, float, float]  # m, the planned leader's position at t_s
    duration: float  # s, from t_s until progress resumes or the plan ends

    def to_json(self) -> dict[str, Any]:
        return {"time": self.time, "position": list(self.position), "duration": self.duration}

    @classmethod
    def from_json(cls, data: Mapping[str, Any] | None) -> Stall | None:
        if data is None:
            return None
        return cls(data["time"], tuple(data["position"]), data["duration"])


def least_so_far(d: np.ndarray) -> np.ndarray:
    """(..., N) the running minimum along the last axis, a NaN counted as +inf (no position)."""
    d = np.asarray(d, float)
    return np.minimum.accumulate(np.where(np.isnan(d), np.inf, d), axis=-1)


def _fallen(best: np.ndarray, a, b, tol: float) -> np.ndarray:
    """best[..., a] - best[..., b] >= tol (inf - inf, no position at all, is no progress)."""
    with np.errstate(invalid="ignore"):
        return (best[..., a] - best[..., b]) >= tol


def find_stall(
    t, p_lead, target, wing_dist, stall_time, lead_tol, wing_tol, to_go=None
) -> Stall | None:
    """The plan's first stall or None (module doc).

    t (N,) s; p_lead (N, 3) m the planned leader; target (3,) m; wing_dist (W, N) m each
    wingman's distance to its rigid slot; stall_time s; lead_tol m (``arrival_within``, also the
    arrival radius); wing_tol m (``formed_within``); to_go (N,) m the leader's distance to go
    (``scoring.geodesic``, the way round the obstacles), which its progress is measured on
    (None: the straight distance).
    """
    t = np.asarray(t, float)
    n = t.size
    lead = np.linalg.norm(np.asarray(p_lead, float) - np.asarray(target, float), axis=-1)
    lead_best = least_so_far(lead if to_go is None else np.asarray(to_go, float))
    wing_best = least_so_far(np.asarray(wing_dist, float).reshape(-1, n))
    arrived = lead <= lead_tol
    ends = np.searchsorted(t, t + stall_time - TIME_EPS)
    s = np.flatnonzero(ends < n)
    if not s.size:
        return None
    e = ends[s]
    count = np.concatenate([[0], np.cumsum(arrived)])
    away = count[e + 1] == count[s]  # never within arrival_within over [t_s, t_end]
    still = ~_fallen(lead_best, s, e, lead_tol) & ~_fallen(wing_best, s, e, wing_tol).any(0)
    hits = s[still & away]
    if not hits.size:
        return None
    k = int(hits[0])
    later = np.arange(k + 1, n)
    resumed = _resumed(lead_best, wing_best, arrived, k, later, lead_tol, wing_tol)
    end = int(later[resumed][0]) if resumed.any() else n - 1
    return Stall(float(t[k]), tuple(float(x) for x in np.asarray(p_lead)[k]), float(t[end] - t[k]))


def _resumed(lead_best, wing_best, arrived, k, later, lead_tol, wing_tol) -> np.ndarray:
    """(len(later),) bool: progress against sample k at each later sample (module doc)."""
    with np.errstate(invalid="ignore"):
        lead = (lead_best[k] - lead_best[later]) >= lead_tol
        wing = ((wing_best[:, [k]] - wing_best[:, later]) >= wing_tol).any(0)
    return lead | wing | arrived[later]

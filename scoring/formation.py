"""The formation scores of one judgement (``scoring.rigid.Judgement``), planned or flown.

Per wingman: max, p95 and RMS of its scored samples, its forming time, its excused share (of
its scored time: the samples from the end of its forming hold to the end of the mission), its
share in bound and its closest approach outside exclusions. Overall: each of max, p95 and RMS is
the worst wingman's own (``_wingman`` names it), the pooled p95 and RMS of all scored samples
beside them, the largest forming time and excused share, the least share in bound.
"""

from __future__ import annotations

import math

import numpy as np

from .results import Closest, FormationScore, WingmanFormation
from .rigid import Judgement, shape_errors

__all__ = ["formation_scores", "intervals", "shape_max"]


def intervals(mask: np.ndarray, t: np.ndarray) -> list[list[float]]:
    """The [start, end] times (s) of the runs of True in ``mask`` (N,) over times ``t`` (N,)."""
    mask = np.asarray(mask, bool)
    if not mask.any():
        return []
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [[float(t[a]), float(t[b])] for a, b in zip(starts, ends, strict=False)]


def finite_max(values: np.ndarray) -> float:
    """The largest finite value, 0 when there is none."""
    values = values[np.isfinite(values)]
    return float(values.max()) if values.size else 0.0


def _stats(values: np.ndarray) -> tuple[float | None, float | None, float | None]:
    """(max, p95, rms) of the finite values, or Nones when there are none."""
    values = np.asarray(values, float)
    values = values[np.isfinite(values)]
    if not values.size:
        return None, None, None
    return (
        float(values.max()),
        float(np.percentile(values, 95)),
        float(np.sqrt(np.mean(values**2))),
    )


def shape_max(j: Judgement, p: np.ndarray, offsets: np.ndarray) -> float | None:
    """The largest shape error once every wingman has formed (None if one never did)."""
    if len(offsets) == 0 or np.any(j.first_scored >= len(j.t)):
        return None
    start = int(j.first_scored.max())
    err = shape_errors(p[:, start:], offsets)
    return finite_max(err) if err.size else None


def closest(j: Judgement, w: int) -> Closest | None:
    """Wingman w's least distance to its slot over its samples outside exclusions, and its
    time (the first such sample); None when every sample is excused."""
    d = np.where(~j.any_excused[w] & np.isfinite(j.distance[w]), j.distance[w], np.inf)
    k = int(np.argmin(d))
    return None if d[k] == np.inf else Closest(float(d[k]), float(j.t[k]))


def _wingman(j: Judgement, w: int, bound: float) -> WingmanFormation:
    mx, p95, rms = _stats(np.where(j.scored[w], j.distance[w], np.nan))
    after = j.after_hold[w]
    in_bound = float(np.mean(j.distance[w][after] <= bound)) if after.any() else None
    share = float(np.mean(j.any_excused[w][after])) if after.any() else None
    formed = j.formed_time[w]
    spans = {
        reason: tuple(tuple(span) for span in intervals(mask[w], j.t))
        for reason, mask in j.excused.items()
    }
    return WingmanFormation(
        formation_error_max=mx,
        formation_error_p95=p95,
        formation_error_rms=rms,
        formation_time=None if math.isnan(formed) else float(formed - j.t[0]),
        formation_excused_share=share,
        formation_time_in_bound=in_bound,
        formation_closest=closest(j, w),
        formation_excused=spans,
    )


def _worst(names, values) -> tuple[float | None, str | None]:
    """The largest of ``values`` that is not None, and the name beside it (the first of ties)."""
    known = [(v, n) for n, v in zip(names, values, strict=True) if v is not None]
    if not known:
        return None, None
    best = max(v for v, _ in known)
    return best, next(n for v, n in known if v == best)


def formation_scores(
    j: Judgement, names, bound: float, shape: float | None
) -> tuple[FormationScore, tuple[WingmanFormation, ...]]:
    """(overall, per wingman in ``names`` order) of one judgement; ``bound`` the formation
    error bound (for ``formation_time_in_bound``), ``shape`` its shape error."""
    per = tuple(_wingman(j, w, bound) for w in range(len(names)))
    _, p95_pooled, rms_pooled = _stats(np.where(j.scored, j.distance, np.nan))
    worst = {
        key: _worst(names, [getattr(r, key) for r in per])
        for key in ("formation_error_max", "formation_error_p95", "formation_error_rms")
    }
    times = [r.formation_time for r in per]
    in_bound = [r.formation_time_in_bound for r in per]
    overall = FormationScore(
        formation_error_max=worst["formation_error_max"][0],
        formation_error_max_wingman=worst["formation_error_max"][1],
        formation_error_p95=worst["formation_error_p95"][0],
        formation_error_p95_wingman=worst["formation_error_p95"][1],
        formation_error_p95_pooled=p95_pooled,
        formation_error_rms=worst["formation_error_rms"][0],
        formation_error_rms_wingman=worst["formation_error_rms"][1],
        formation_error_rms_pooled=rms_pooled,
        formation_time=None if None in times or not times else max(times),
        formation_excused_share=_worst(names, [r.formation_excused_share for r in per])[0],
        formation_time_in_bound=None if None in in_bound or not in_bound else min(in_bound),
        never_formed=tuple(n for n, r in zip(names, per, strict=True) if r.formation_time is None),
        formation_shape_error_max=shape,
    )
    return overall, per

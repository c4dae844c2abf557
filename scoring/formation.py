"""The formation scores of one judgement (``scoring.rigid.Judgement``), planned or flown."""

from __future__ import annotations

import math

import numpy as np

from .results import FormationScore, WingmanFormation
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


def _wingman(j: Judgement, w: int, bound: float) -> WingmanFormation:
    mx, p95, rms = _stats(np.where(j.scored[w], j.distance[w], np.nan))
    after = j.after_hold[w]
    in_bound = float(np.mean(j.distance[w][after] <= bound)) if after.any() else None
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
        formation_excused_share=float(j.any_excused[w].mean()),
        formation_time_in_bound=in_bound,
        formation_excused=spans,
    )


def formation_scores(
    j: Judgement, names, bound: float, shape: float | None
) -> tuple[FormationScore, tuple[WingmanFormation, ...]]:
    """(overall, per wingman in ``names`` order) of one judgement; ``bound`` the formation
    error bound (for ``formation_time_in_bound``), ``shape`` its shape error."""
    per = tuple(_wingman(j, w, bound) for w in range(len(names)))
    mx, p95, rms = _stats(np.where(j.scored, j.distance, np.nan))
    times = [r.formation_time for r in per]
    shares = [r.formation_time_in_bound for r in per]
    overall = FormationScore(
        formation_error_max=mx,
        formation_error_p95=p95,
        formation_error_rms=rms,
        formation_time=None if None in times or not times else max(times),
        formation_excused_share=max((r.formation_excused_share for r in per), default=0.0),
        formation_time_in_bound=None if None in shares or not shares else min(shares),
        never_formed=tuple(n for n, r in zip(names, per, strict=True) if r.formation_time is None),
        formation_shape_error_max=shape,
    )
    return overall, per

"""Assertion helpers for users' pytest checks on a run (see harness.pytest_plugin)."""

from __future__ import annotations

from typing import Any

from scoring.results import Scores, as_scores
from scoring.verdicts import Verdict, beyond, format_value


def _scores(result_or_metrics: Any) -> Scores:
    """The scores of a run result, a ``Scores`` or a metrics.json dict."""
    return as_scores(getattr(result_or_metrics, "metrics", result_or_metrics))


def assert_bounds(result_or_metrics: Any, *, only: tuple[str, ...] | None = None) -> None:
    """Fail, listing every failed bound with its value and limit, unless all bounds held.

    only: check just these bound names (e.g. ``("tracking_error_max",)``).
    """
    rows = _scores(result_or_metrics).bounds
    if only is not None:
        missing = set(only) - {r.name for r in rows}
        if missing:
            raise AssertionError(f"no such bound: {sorted(missing)}")
        rows = tuple(r for r in rows if r.name in only)
    failed = [r for r in rows if not r.passed]
    if failed:
        text = "; ".join(_failure(r) for r in failed)
        raise AssertionError(f"{len(failed)} bound(s) failed: {text}")


def _failure(row: Verdict) -> str:
    """``name = value (limit L)``, with the row's reason where it says more than that."""
    plain = {beyond(row.value, row.limit, side) for side in ("above", "below")}
    reason = f": {row.why}" if row.why and row.why not in plain else ""
    return f"{row.name} = {format_value(row.value)} (limit {format_value(row.limit)}{reason})"


def assert_metric(
    result_or_metrics: Any,
    name: str,
    *,
    below: float | None = None,
    above: float | None = None,
    uav: str | None = None,
) -> float:
    """Check one metric of metrics.json by its key (optionally one UAV's, a key of its
    ``per_uav`` entry) against a limit; return its value."""
    m = _scores(result_or_metrics).to_json()
    source = m["per_uav"][uav] if uav is not None else m
    if name not in source:
        raise AssertionError(
            f"no metric {name!r}{f' for {uav}' if uav else ''}; have {sorted(source)}"
        )
    value = source[name]
    where = f"{name}{f'[{uav}]' if uav else ''}"
    if value is None and (below is not None or above is not None):
        raise AssertionError(f"{where} was not measured (null): e.g. a wingman that never formed")
    if below is not None and not value < below:
        raise AssertionError(f"{where} = {value} is not below {below}")
    if above is not None and not value > above:
        raise AssertionError(f"{where} = {value} is not above {above}")
    return value

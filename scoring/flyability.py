"""Flyability: could the airframe fly the plan? Scored from ``flight.npz``, never from what the
controller says about itself.

``flyability(flight)`` reads the control-rate accumulators of the flight
(``flight.tick_stats``: clipped ticks, the largest tilt, the least thrust margin) and the logged
states, per UAV and overall (max over UAVs; min for ``thrust_margin_min``), as ``Flyability``:

- ``rotor_saturation_share``: share of control ticks (up to a crash) where some rotor's
  command lay outside its limits;
- ``tilt_max``: rad, the largest tilt at any control tick;
- ``thrust_margin_min``: least (available - commanded total thrust) / weight (negative: the
  controller asked for more than the rotors give);
- ``tracking_error_p95``: m, 95th percentile of |p - ref_p| over the logged samples up to a
  crash;
- ``tracking_error_stable_max``: m, the largest |p - ref_p| in "stable flight" (the paper's):
  outside the first ``STABLE_AFTER`` s and outside ``STABLE_HOLD`` s after any moment the
  UAV's reference acceleration exceeds ``STABLE_ACCEL`` (its control-rate peak between samples,
  ``ref_a_peak``), up to a crash. None where no sample is left.

Flyability is how the airframe flew while it flew: every measure stops at a crash (the
``crashes`` row fails the run). The tracking error of ``metrics.json``
(``tracking_error_max``, ``_rms``) does not: ``tracking_errors(flight)`` counts a crashed UAV's
logged wreck (``flight.p``, frozen where it came down) against ``ref_p`` from its crash on.

``flyability_bounds(scenario, overall)`` gives the ``Verdict`` rows:
``tracking_error_stable_max`` at most 1 m by default on scenarios with obstacles (zones or
non-flat terrain), the other keys only where ``[bounds]`` gives them.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .limits import has_obstacles
from .rigid import after_crash
from .verdicts import Verdict, beyond

__all__ = [
    "STABLE_ACCEL",
    "STABLE_AFTER",
    "STABLE_DEFAULT_OBSTACLES",
    "STABLE_HOLD",
    "Flyability",
    "flyability",
    "flyability_bounds",
    "stable_mask",
    "tracking_errors",
]

STABLE_AFTER = 10.0  # s, the start excluded from stable flight
STABLE_ACCEL = 2.0  # m/s^2, a reference acceleration above it is a manoeuvre
STABLE_HOLD = 5.0  # s, excluded after each manoeuvre
STABLE_DEFAULT_OBSTACLES = 1.0  # m, the paper's "under 1 m in stable flight" (complex scenario)
_LEAST = {"least": True}  # the overall value is the least of the UAVs', its bound a floor
_STABLE = {"stable": True}  # None passes (no stable flight); a default bound with obstacles


@dataclass(frozen=True)
class Flyability:
    """The flyability of one UAV, or overall (module doc); None where it cannot be measured.
    Each field is also the ``[bounds]`` key that bounds it."""

    rotor_saturation_share: float | None
    tilt_max: float | None
    thrust_margin_min: float | None = field(metadata=_LEAST)
    tracking_error_p95: float | None
    tracking_error_stable_max: float | None = field(metadata=_STABLE)

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Flyability:
        return cls(**{f.name: data[f.name] for f in dataclasses.fields(cls)})


def tracking_errors(flight, up_to_crash: bool = False) -> np.ndarray:
    """(U, M) m, |p - ref_p| at every logged sample (a crashed UAV: its wreck from its crash
    on); ``up_to_crash``: NaN after a crash instead (flyability, module doc)."""
    err = np.linalg.norm(np.asarray(flight.p) - np.asarray(flight.ref_p), axis=-1)
    if not up_to_crash:
        return err
    return np.where(after_crash(flight), np.nan, err)


def stable_mask(flight) -> np.ndarray:
    """(U, M) bool, the samples in stable flight (module doc)."""
    t = np.asarray(flight.t, float)
    ref_a_peak, ref_a = getattr(flight, "ref_a_peak", None), getattr(flight, "ref_a", None)
    if ref_a_peak is not None:
        peak = np.asarray(ref_a_peak, float)
    elif ref_a is not None:
        peak = np.linalg.norm(np.asarray(ref_a, float), axis=-1)
    else:
        return np.zeros(np.shape(flight.p)[:2], bool)
    m = t.size
    stable = np.broadcast_to(t >= t[0] + STABLE_AFTER, peak.shape).copy()
    if m < 2:
        return stable
    dt = float(t[1] - t[0])
    hold = int(np.ceil(STABLE_HOLD / dt - 1e-9))
    # Sample i's peak covers (t[i-1], t[i]]: samples i-1 ... i+hold are excluded, i.e. sample
    # j is out if some manoeuvre sample lies in j-hold ... j+1.
    bad = np.concatenate([np.zeros((peak.shape[0], 1)), np.cumsum(peak > STABLE_ACCEL, axis=1)], 1)
    j = np.arange(m)
    lo, hi = np.maximum(j - hold, 0), np.minimum(j + 1, m - 1)
    stable &= (bad[:, hi + 1] - bad[:, lo]) == 0
    return stable


def _per_uav(flight) -> dict[str, np.ndarray]:
    """Field of ``Flyability`` -> (U,) values, NaN where not measured."""
    nan = np.full(len(flight.names), np.nan)

    def arr(name: str) -> np.ndarray:
        value = getattr(flight, name, None)
        return nan if value is None else np.asarray(value, float)

    ticks, clipped = getattr(flight, "control_ticks", None), getattr(flight, "clipped_ticks", None)
    share = (
        nan
        if ticks is None or clipped is None
        else arr("clipped_ticks") / np.maximum(arr("control_ticks"), 1.0)
    )
    err = tracking_errors(flight, up_to_crash=True)
    stable = np.where(stable_mask(flight), err, np.nan)
    with np.errstate(all="ignore"):
        p95 = np.array([np.nanpercentile(e, 95) if np.any(np.isfinite(e)) else np.nan for e in err])
        stable_max = np.array([np.nanmax(e) if np.any(np.isfinite(e)) else np.nan for e in stable])
    return dict(
        rotor_saturation_share=share,
        tilt_max=arr("tilt_max"),
        thrust_margin_min=arr("thrust_margin_min"),
        tracking_error_p95=p95,
        tracking_error_stable_max=stable_max,
    )


def _num(x: float) -> float | None:
    return None if not np.isfinite(x) else float(x)


def flyability(flight) -> tuple[Flyability, tuple[Flyability, ...]]:
    """(overall, per UAV in the flight's order): the module doc's measures; a value that
    cannot be measured (a file without the accumulators, no stable sample) is None."""
    per = _per_uav(flight)
    overall = {}
    for f in dataclasses.fields(Flyability):
        values = per[f.name]
        finite = values[np.isfinite(values)]
        if finite.size == 0:
            overall[f.name] = None
        else:
            overall[f.name] = float(finite.min() if f.metadata.get("least") else finite.max())
    uavs = tuple(
        Flyability(**{name: _num(values[i]) for name, values in per.items()})
        for i in range(len(flight.names))
    )
    return Flyability(**overall), uavs


def flyability_bounds(scenario, overall: Flyability) -> list[Verdict]:
    """The flyability rows of the bounds table (module doc)."""
    given = scenario.bounds
    obstacles = has_obstacles(scenario)
    rows: list[Verdict] = []
    for f in dataclasses.fields(Flyability):
        least, stable = f.metadata.get("least", False), f.metadata.get("stable", False)
        limit = getattr(given, f.name, None)
        kind = "bound"
        if limit is None and stable and obstacles:
            limit, kind = STABLE_DEFAULT_OBSTACLES, "default bound"
        if limit is None:
            continue
        value = getattr(overall, f.name)
        if least:
            ok = value is not None and value >= limit
            kind += " (at least)"
        elif stable:
            ok = value is None or value <= limit  # None: no stable flight to score
        else:
            ok = value is not None and value <= limit
        why = None if ok else beyond(value, limit, "below" if least else "above")
        rows.append(Verdict(f.name, value, limit, bool(ok), kind, why))
    return rows

"""The lines a run leads with, on the console and at the top of the report: what went wrong in
words before any table. Each comes from the scores (``metrics.json``), never from the planner.

- a crash: who, when, why (``CRASH: wingman2 at 486 s (flip)``);
- a stall of the plan (``STALL: ...``, ``scoring.stall``);
- a wingman that never formed, with the closest it came to its slot and when;
- a plan whose saved v or a disagree with its positions (``scoring.reference``): the limits
  were judged on the curve the flight follows, not on those arrays.
"""

from __future__ import annotations

from scoring.results import Scores
from scoring.verdicts import closest_text, crash_text, format_value

__all__ = ["headline_notes", "headlines"]


def _crashes(s: Scores) -> list[str]:
    return [
        f"CRASH: {crash_text(u)}: its flown formation and "
        "tracking errors count its wreck from then on"
        for u in s.per_uav
        if u.crash_time is not None
    ]


def _stall(s: Scores) -> list[str]:
    st = s.stalled_at
    if st is None:
        return []
    x, y, z = st.position
    return [
        f"STALL: the plan made no progress for {st.duration:.1f} s from {st.time:.1f} s, the "
        f"leader at ({x:.1f}, {y:.1f}, {z:.1f}) m, {format_value(s.planned_arrival_error)} m "
        "short of the target at the end"
    ]


def _never_formed(s: Scores) -> list[str]:
    out = []
    for u in s.per_uav:
        for label, side in (("planned", u.planned), ("flown", u.flown)):
            if side is not None and side.formation_time is None:
                out.append(
                    f"NEVER FORMED ({label}): {u.name}, {closest_text(side.formation_closest)}"
                )
    return out


def _consistency(s: Scores) -> list[str]:
    c = s.plan_consistency
    if c is None or c.consistent:
        return []
    return [
        f"PLAN INCONSISTENT: its saved v strays {format_value(c.velocity)} m/s (tolerance "
        f"{format_value(c.velocity_tolerance)}) and its saved a {format_value(c.acceleration)} "
        f"m/s² (tolerance {format_value(c.acceleration_tolerance)}) from the curve of its "
        "positions; the planned limits are judged on that curve"
    ]


def headlines(s: Scores) -> list[str]:
    """The run's leading lines, most serious first; empty when there is nothing to say."""
    return _crashes(s) + _stall(s) + _never_formed(s) + _consistency(s)


def headline_notes(s: Scores) -> list[str]:
    """The same facts as ``headlines``, short, for a table's cell (``compare``)."""
    notes = [crash_text(u, "crashed") for u in s.per_uav if u.crash_time is not None]
    if s.stalled_at is not None:
        notes.append(f"stalled at {s.stalled_at.time:.0f} s for {s.stalled_at.duration:.0f} s")
    for u in s.per_uav:
        for label, side in (("", u.planned), (" (flown)", u.flown)):
            if side is not None and side.formation_time is None:
                notes.append(
                    f"{u.name} never formed{label}, {closest_text(side.formation_closest)}"
                )
    if s.plan_consistency is not None and not s.plan_consistency.consistent:
        notes.append("plan inconsistent with its positions")
    return notes

"""The bounds table of a run: which measured numbers are judged, against what, and why they fail.

Each row is a ``Verdict`` (name, value, limit, passed, kind, and ``why`` where a failure has a
reason beyond the number: a wingman that never formed). ``kind``: ``bound`` (given in
``[bounds]``), ``default bound`` (the paper's claim or the scorer's default), ``limit`` (a
``[limits]`` / ``[terrain]`` value the plan must respect), ``flight`` (crashes), ``arrival``.
Every value is one of the run's ``Scores``, measured from the saved arrays.
"""

from __future__ import annotations

from .flyability import flyability_bounds
from .limits import LIMIT_TOLERANCE, limit_of
from .results import FormationScore, Scores
from .verdicts import Verdict, at_least, at_most, format_value

__all__ = ["score_bounds"]


def _kind(given) -> str:
    return "bound" if given is not None else "default bound"


def _formation_error(name: str, side: FormationScore, b, limit: float, kind: str) -> Verdict:
    never = side.never_formed
    why = (
        f"{', '.join(never)} never formed: never within {b.formed_within:g} m of the rigid "
        f"slot for {b.formed_hold:g} s"
        if never
        else None
    )
    row = at_most(name, side.formation_error_max, limit, kind, why=why)
    if never:
        return Verdict(row.name, row.value, row.limit, False, row.kind, row.why)
    if side.formation_error_max is None:
        why = "no scored step: every step after forming was excused"
        return Verdict(row.name, row.value, row.limit, row.passed, row.kind, why)
    return row


def _optional(scenario, s: Scores) -> list[Verdict]:
    """The optional formation bounds, where ``[bounds]`` gives them."""
    b = scenario.bounds
    rows = []
    for name, value, below in (
        ("formation_error_p95", s.planned.formation_error_p95, True),
        ("formation_error_rms", s.planned.formation_error_rms, True),
        ("flown_formation_error_p95", s.flown.formation_error_p95, True),
        ("flown_formation_error_rms", s.flown.formation_error_rms, True),
        ("formation_shape_error_max", s.planned.formation_shape_error_max, True),
        ("flown_formation_shape_error_max", s.flown.formation_shape_error_max, True),
        ("formation_time_in_bound", s.planned.formation_time_in_bound, False),
    ):
        given = getattr(b, name)
        if given is not None:
            rows.append((at_most if below else at_least)(name, value, given, "bound"))
    return rows


def _formation_rows(scenario, s: Scores) -> list[Verdict]:
    b = scenario.bounds
    kind = _kind(b.formation_error_max)
    limit = limit_of(scenario, "formation_error_max")
    rows = [
        _formation_error("formation_error_max", s.planned, b, limit, kind),
        _formation_error("flown_formation_error_max", s.flown, b, limit, kind),
        at_most(
            "formation_excused_share",
            s.planned.formation_excused_share,
            limit_of(scenario, "formation_excused_share"),
            _kind(b.formation_excused_share),
        ),
    ]
    if b.formation_time is not None:
        limit_t, kind_t = b.formation_time, "bound"
    else:
        limit_t = limit_of(scenario, "formation_time_share") * s.mission_time
        kind_t = _kind(b.formation_time_share)
    never = s.planned.never_formed
    why = f"{', '.join(never)} never formed" if never else None
    rows.append(at_most("formation_time", s.planned.formation_time, limit_t, kind_t, why=why))
    return rows + _optional(scenario, s)


def _crashed(s: Scores) -> str | None:
    """Which UAVs crashed, when and why ("wingman2 at 0.9 s (nan)")."""
    hits = [
        f"{u.name} at {format_value(u.crash_time)} s ({u.crash_reason})"
        for u in s.per_uav
        if u.crash_time is not None
    ]
    return "crashed: " + ", ".join(hits) if hits else None


def _limit_rows(scenario, s: Scores) -> list[Verdict]:
    """The plan's speeds and accelerations, then zones, clearance and separation per side."""
    lim, k = scenario.limits, s.planned_kinematics
    rows = [
        at_most("planned_v_horizontal_max", k.v_horizontal_max, lim.v_horizontal, "limit",
                LIMIT_TOLERANCE),
        at_most("planned_v_vertical_max", k.v_vertical_max, lim.v_vertical, "limit",
                LIMIT_TOLERANCE),
        at_most("planned_a_horizontal_max", k.a_horizontal_max, lim.a_horizontal, "limit",
                LIMIT_TOLERANCE),
        at_most("planned_a_vertical_max", k.a_vertical_max, lim.a_vertical, "limit",
                LIMIT_TOLERANCE),
    ]  # fmt: skip
    floor = "limit (at least)"
    for names, side in (
        (("planned_zone_penetration_max", "planned_min_clearance", "planned_min_separation"),
         s.planned_safety),
        (("flown_zone_penetration_max", "flown_min_clearance", "flown_min_separation"),
         s.flown_safety),
    ):  # fmt: skip
        zone, clearance, separation = names
        rows.append(at_most(zone, side.zone_penetration_max, 0.0, "limit"))
        rows.append(at_least(clearance, side.min_clearance, scenario.terrain.clearance, floor,
                             LIMIT_TOLERANCE))  # fmt: skip
        if side.min_separation is not None:
            rows.append(at_least(separation, side.min_separation, lim.separation, floor,
                                 LIMIT_TOLERANCE))  # fmt: skip
    return rows


def score_bounds(scenario, s: Scores) -> tuple[Verdict, ...]:
    """The bounds table of the scores ``s`` (whatever ``s.bounds`` holds is not read)."""
    rows = [
        at_most(
            "tracking_error_max",
            s.tracking.tracking_error_max,
            limit_of(scenario, "tracking_error_max"),
            _kind(scenario.bounds.tracking_error_max),
        ),
        *_formation_rows(scenario, s),
        at_most("crashes", s.crashes, 0, "flight", why=_crashed(s)),
        *_limit_rows(scenario, s),
        at_most(
            "planned_arrival_error",
            s.planned_arrival_error,
            scenario.bounds.arrival_within,
            "arrival",
            why="the leader's last planned position is not at the target",
        ),
    ]
    return tuple(rows) + tuple(flyability_bounds(scenario, s.flyability))

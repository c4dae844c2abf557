"""The bounds table of a run: which measured numbers are judged, against what, and why they fail.

Each row is a ``Verdict`` (name, value, limit, passed, kind, and ``why`` where a failure has a
reason beyond the number). ``kind``: ``bound`` (given in ``[bounds]``), ``default bound`` (the
paper's claim or the scorer's default), ``limit`` (a ``[limits]`` / ``[terrain]`` value the
plan must respect), ``flight`` (crashes), ``arrival``, ``progress`` (``stalled``: its value the
stall's start, None when the plan never stalls, its limit ``[bounds] stall_time``).
Every value is one of the run's ``Scores``, measured from the saved arrays.

The formation rows of a side (its ``formation_error_max``, and the optional p95, RMS and shape
rows) fail, whatever their values, when a wingman of that side never formed ("wingman2 never
formed (closest 3.2 m at 140 s)"), and on the flown side when any UAV crashed ("wingman2
crashed at 486 s (flip)"): a crash breaks the flown formation (``scoring.rigid``).
"""

from __future__ import annotations

from .flyability import flyability_bounds
from .limits import LIMIT_TOLERANCE, limit_of
from .results import FormationScore, Scores
from .verdicts import Verdict, at_least, at_most, closest_text, crash_text, format_value

__all__ = ["score_bounds"]


def _kind(given) -> str:
    return "bound" if given is not None else "default bound"


def _never_formed(s: Scores, flown: bool) -> list[str]:
    """For each wingman of one side that never formed: "wingman2 never formed (closest 3.2 m at
    140 s)"."""
    out = []
    for u in s.per_uav[1:]:
        side = u.flown if flown else u.planned
        if side is None or side.formation_time is not None:
            continue
        out.append(f"{u.name} never formed ({closest_text(side.formation_closest)})")
    return out


def _formation_why(scenario, s: Scores, flown: bool) -> str | None:
    """Why a side's formation rows fail whatever their values: wingmen that never formed (and
    the forming test), and on the flown side every crash ("wingman2 crashed at 486 s (flip)")."""
    b = scenario.bounds
    never = _never_formed(s, flown)
    parts = []
    if never:
        test = f"never within {b.formed_within:g} m of the rigid slot for {b.formed_hold:g} s"
        parts.append(f"{', '.join(never)}: {test}")
    if flown:
        parts += [crash_text(u, "crashed") for u in s.per_uav if u.crash_time is not None]
    return "; ".join(parts) or None


def _judged(row: Verdict, why: str | None) -> Verdict:
    """``row``, failed with ``why`` where the side has a reason to fail (``_formation_why``),
    after the value's own reason where it has one."""
    if why is None:
        return row
    if row.value is not None and not row.passed and row.why:
        why = f"{row.why}; {why}"
    return Verdict(row.name, row.value, row.limit, False, row.kind, why)


def _formation_error(name: str, side: FormationScore, limit: float, kind: str, why) -> Verdict:
    row = at_most(name, side.formation_error_max, limit, kind)
    if why is None and side.formation_error_max is None:
        why = "no scored step: every step after forming was excused"
        return Verdict(row.name, row.value, row.limit, row.passed, row.kind, why)
    return _judged(row, why)


def _optional(scenario, s: Scores, why: tuple[str | None, str | None]) -> list[Verdict]:
    """The optional formation bounds, where ``[bounds]`` gives them; ``why`` (planned, flown)
    each side's reason to fail (``_formation_why``)."""
    b = scenario.bounds
    rows = []
    for name, value, below, side in (
        ("formation_error_p95", s.planned.formation_error_p95, True, 0),
        ("formation_error_rms", s.planned.formation_error_rms, True, 0),
        ("flown_formation_error_p95", s.flown.formation_error_p95, True, 1),
        ("flown_formation_error_rms", s.flown.formation_error_rms, True, 1),
        ("formation_shape_error_max", s.planned.formation_shape_error_max, True, 0),
        ("flown_formation_shape_error_max", s.flown.formation_shape_error_max, True, 1),
        ("formation_time_in_bound", s.planned.formation_time_in_bound, False, 0),
    ):
        given = getattr(b, name)
        if given is not None:
            row = (at_most if below else at_least)(name, value, given, "bound")
            rows.append(_judged(row, why[side]))
    return rows


def _excused_share(scenario, s: Scores) -> Verdict:
    """The planned excused share; None (no wingman formed) fails and says who never formed."""
    b = scenario.bounds
    row = at_most("formation_excused_share", s.planned.formation_excused_share,
                  limit_of(scenario, "formation_excused_share"), _kind(b.formation_excused_share))  # fmt: skip
    never = _never_formed(s, flown=False)
    if row.value is None and never:
        return Verdict(row.name, None, row.limit, False, row.kind,
                       f"no scored time: {', '.join(never)}")  # fmt: skip
    return row


def _formation_rows(scenario, s: Scores) -> list[Verdict]:
    b = scenario.bounds
    kind = _kind(b.formation_error_max)
    limit = limit_of(scenario, "formation_error_max")
    why = (_formation_why(scenario, s, False), _formation_why(scenario, s, True))
    rows = [
        _formation_error("formation_error_max", s.planned, limit, kind, why[0]),
        _formation_error("flown_formation_error_max", s.flown, limit, kind, why[1]),
        _excused_share(scenario, s),
    ]
    if b.formation_time is not None:
        limit_t, kind_t = b.formation_time, "bound"
    else:
        limit_t = limit_of(scenario, "formation_time_share") * s.mission_time
        kind_t = _kind(b.formation_time_share)
    never = _never_formed(s, flown=False)
    rows.append(at_most("formation_time", s.planned.formation_time, limit_t, kind_t,
                        why=", ".join(never) or None))  # fmt: skip
    return rows + _optional(scenario, s, why)


def _stalled(scenario, s: Scores) -> Verdict:
    """``stalled``: passes when the plan never stalls (``scoring.stall``)."""
    st, limit = s.stalled_at, scenario.bounds.stall_time
    if st is None:
        return Verdict("stalled", None, limit, True, "progress")
    at = ", ".join(f"{x:.0f}" for x in st.position)
    why = (f"the plan stalls at {format_value(st.time)} s at ({at}) m for "
           f"{format_value(st.duration)} s: no progress for {format_value(limit)} s")  # fmt: skip
    return Verdict("stalled", st.time, limit, False, "progress", why)


def _crashed(s: Scores) -> str | None:
    """Which UAVs crashed, when and why ("wingman2 at 0.9 s (nan)")."""
    hits = [crash_text(u) for u in s.per_uav if u.crash_time is not None]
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
        _stalled(scenario, s),
    ]
    return tuple(rows) + tuple(flyability_bounds(scenario, s.flyability))

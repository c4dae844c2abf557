"""The report's section on the curve the flight followed: the plan's consistency with its
positions, path length, jerk and the rotors' energy, per UAV and for the formation
(``scoring.reference``, ``scoring.smoothness``; docs/scoring.md)."""

from __future__ import annotations

from scoring.results import Scores
from scoring.verdicts import format_value

__all__ = ["effort_section"]

_HEAD = (
    "| UAV | path (m) | reference jerk rms / peak (m/s³) | reference acceleration jump max "
    "(m/s²) | flown jerk rms / peak (m/s³) | rotor energy (kJ) |"
)


def _kj(joules: float | None, reason: str | None) -> str:
    return f"not computed: {reason}" if joules is None else f"{joules / 1000:.2f}"


def _row(name: str, path: float | None, s) -> str:
    return (
        f"| {name} | {format_value(path)} | {format_value(s.reference_jerk_rms)} / "
        f"{format_value(s.reference_jerk_peak)} | {format_value(s.reference_acceleration_jump_max)} | "
        f"{format_value(s.flown_jerk_rms)} / {format_value(s.flown_jerk_peak)} | "
        f"{_kj(s.rotor_energy, s.rotor_energy_reason)} |"
    )


def _consistency(m: Scores) -> str:
    c = m.plan_consistency
    if c is None:
        return "The plan's consistency was not measured."
    verdict = "consistent" if c.consistent else "**inconsistent**"
    return (
        f"The plan's saved arrays are {verdict} with the curve of its positions: v strays "
        f"{format_value(c.velocity)} m/s (tolerance {format_value(c.velocity_tolerance)} m/s), a "
        f"{format_value(c.acceleration)} m/s² (tolerance {format_value(c.acceleration_tolerance)} "
        "m/s²). The planned speed and acceleration limits are judged on that curve (the cubic "
        "Hermite of p and v the flight follows), never on the saved a."
    )


def effort_section(m: Scores) -> list[str]:
    """The section's lines; empty for scores read from a file without these numbers."""
    if m.smoothness is None:
        return []
    rows = [_row(u.name, u.path_length, u.smoothness) for u in m.per_uav if u.smoothness]
    total = sum(u.path_length or 0.0 for u in m.per_uav)
    return [
        "",
        "## The curve flown: consistency, smoothness and effort",
        "",
        _consistency(m),
        "",
        _HEAD,
        "| --- | ---: | ---: | ---: | ---: | ---: |",
        *rows,
        _row("formation", total, m.smoothness),
        "",
        "Formation: path summed, jerk peaks the largest, jerk rms over all UAVs' time pooled, "
        "energy summed. The flown jerk is the second difference of the logged velocity at the "
        "log rate; the energy the rotors' drag torque times speed, integrated over the log.",
    ]

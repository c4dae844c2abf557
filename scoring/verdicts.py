"""One row of a run's bounds table (``Verdict``) and how its numbers read to people.

A row names a measured number (a key of ``metrics.json``), its value, the limit it is judged
against, whether it held, what kind of limit that is, and, for a failure, why.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["Verdict", "at_least", "at_most", "beyond", "closest_text", "crash_text", "format_value"]


def format_value(value: Any, missing: str = "none") -> str:
    """A bounds-table value for people: 4 significant digits, ``missing`` for None."""
    if value is None:
        return missing
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def crash_text(uav, verb: str = "") -> str:
    """ "wingman2 at 486 s (flip)" (or "wingman2 crashed at ..." with ``verb``) for a UAV's
    scores (``UavScore``) with a crash."""
    who = f"{uav.name} {verb}" if verb else uav.name
    why = f" ({uav.crash_reason})" if uav.crash_reason else ""
    return f"{who} at {format_value(uav.crash_time)} s{why}"


def closest_text(closest) -> str:
    """ "closest 3.2 m at 140 s" for a wingman's closest approach to its slot (``Closest``), or
    that every sample was excused (None)."""
    if closest is None:
        return "every sample excused"
    return f"closest {format_value(closest.distance)} m at {format_value(closest.time)} s"


def beyond(value, limit, side: str) -> str:
    """The plain reason of a failed row: the value against its limit."""
    if value is None:
        return "nothing to measure it on"
    return f"{format_value(value)} is {side} the limit {format_value(limit)}"


@dataclass(frozen=True)
class Verdict:
    """A row of the bounds table; ``why`` only on a failure whose reason is known."""

    name: str  # the metric judged (its key in metrics.json)
    value: float | int | None
    limit: float | int
    passed: bool
    kind: str  # "bound", "default bound", "limit", "limit (at least)", "flight", "arrival", ...
    why: str | None = None

    def to_json(self) -> dict[str, Any]:
        """The row as ``metrics.json`` holds it: name, value, limit, pass, kind (and why)."""
        row = {
            "name": self.name,
            "value": self.value,
            "limit": self.limit,
            "pass": self.passed,
            "kind": self.kind,
        }
        if self.why is not None:
            row["why"] = self.why
        return row

    @classmethod
    def from_json(cls, row: dict[str, Any]) -> Verdict:
        return cls(row["name"], row["value"], row["limit"], bool(row["pass"]), row["kind"],
                   row.get("why"))  # fmt: skip

    def shown(self) -> tuple[str, str]:
        """The value and limit as people read them (``format_value``); a formation value that
        is missing because a wingman never formed reads "never formed"."""
        never = self.value is None and "never formed" in (self.why or "")
        missing = "never formed" if never else ("no stall" if self.kind == "progress" else "none")
        return format_value(self.value, missing), format_value(self.limit)

    @property
    def verdict(self) -> str:
        """``pass``, or ``FAIL`` with its reason where there is one."""
        return "pass" if self.passed else "FAIL" + (f": {self.why}" if self.why else "")


def _make(name, value, limit, ok, kind, why) -> Verdict:
    return Verdict(name, value, limit, bool(ok), kind, why if why and not ok else None)


def at_most(name, value, limit, kind, slack=0.0, why=None) -> Verdict:
    """A row that holds when ``value`` is at most ``limit`` (times 1 + ``slack``)."""
    ok = value is not None and value <= limit * (1.0 + slack)
    return _make(name, value, limit, ok, kind, why or beyond(value, limit, "above"))


def at_least(name, value, limit, kind, slack=0.0) -> Verdict:
    """A row that holds when ``value`` is at least ``limit`` (times 1 - ``slack``)."""
    ok = value is not None and value >= limit * (1.0 - slack)
    return _make(name, value, limit, ok, kind, beyond(value, limit, "below"))

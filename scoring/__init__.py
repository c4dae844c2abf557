"""Scoring: every number of a run's ``metrics.json``, from its saved arrays, scenario and world.

A stage between ``flight`` and ``harness``: it reads numpy arrays (a plan, a flight), the
``contract`` scenario and the ``terrain`` world, and never imports mujoco, matplotlib, the
flight or the planner. ``compute_metrics(scenario, world, plan, flight)`` returns ``Scores``
(``results``), whose ``to_json()`` is ``metrics.json``; ``rigid`` rebuilds the formation,
``formation`` scores it, ``stall`` finds where the plan stops making progress, ``flyability``
scores the airframe, ``bounds`` and ``limits`` judge the numbers, and ``verdicts`` holds a row
of the bounds table and how it reads.
"""

from __future__ import annotations

from .bounds import score_bounds
from .flyability import Flyability, flyability, flyability_bounds, stable_mask, tracking_errors
from .formation import intervals
from .limits import default_bounds, limit_of
from .metrics import compute_metrics, leader_lateral_deviation, separations
from .results import (
    Closest,
    FormationScore,
    Kinematics,
    Safety,
    Scores,
    Tracking,
    UavScore,
    WingmanFormation,
    as_scores,
)
from .rigid import check_excuse_radii
from .stall import Stall, find_stall
from .verdicts import Verdict, beyond, format_value

__all__ = [
    "Closest",
    "Flyability",
    "FormationScore",
    "Kinematics",
    "Safety",
    "Scores",
    "Stall",
    "Tracking",
    "UavScore",
    "Verdict",
    "WingmanFormation",
    "as_scores",
    "beyond",
    "check_excuse_radii",
    "compute_metrics",
    "default_bounds",
    "find_stall",
    "flyability",
    "flyability_bounds",
    "format_value",
    "intervals",
    "leader_lateral_deviation",
    "limit_of",
    "score_bounds",
    "separations",
    "stable_mask",
    "tracking_errors",
]

"""Parameters of the planner: the ``[formation]``, ``[limits]`` and ``[planner]`` tables.

Pure data, validated once by the scenario loader (``uavform.scenario``): field metadata states
the range checks ("gt", "ge", "le", "ordered"). The coefficients are those of PAPER.md section 1.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal


@dataclass(frozen=True)
class FormationSpec:
    """``[formation]``: slots of the wingmen in the leader's virtual velocity frame.

    Frame of the slots: x forward along the leader's velocity, y left, z up (PAPER.md Eqs. 5-8).
    "herringbone": the V of the paper's Fig. 2, wingmen alternating left and right arms, each
    arm ``spacing`` apart, the arms ``angle_deg`` apart. "custom": ``slots`` given explicitly.
    """

    shape: Literal["herringbone", "custom"] = "herringbone"
    spacing: float = field(default=200.0, metadata={"gt": 0.0})  # m between neighbours on an arm
    angle_deg: float = field(default=120.0, metadata={"gt": 0.0, "lt": 180.0})  # deg, apex angle
    slots: tuple[tuple[float, float, float], ...] | None = None  # m, body-frame offsets (custom)


@dataclass(frozen=True)
class Limits:
    """``[limits]``: performance bounds of every UAV (paper Sec. 6.1, 7.1)."""

    v_horizontal: float = field(default=10.0, metadata={"gt": 0.0})  # m/s
    v_vertical: float = field(default=5.0, metadata={"gt": 0.0})  # m/s
    a_horizontal: float = field(default=10.0, metadata={"gt": 0.0})  # m/s^2
    a_vertical: float = field(default=10.0, metadata={"gt": 0.0})  # m/s^2
    separation: float = field(default=20.0, metadata={"gt": 0.0})  # m, inter-UAV safe radius


@dataclass(frozen=True)
class PlannerParams:
    """``[planner]``: time step and the field and cost coefficients (PAPER.md section 1)."""

    dt: float = field(default=0.1, metadata={"gt": 0.0})  # s, planner time step
    t_max: float = field(default=4000.0, metadata={"gt": 0.0})  # s, give up (failure) after this

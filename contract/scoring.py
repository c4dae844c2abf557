"""Parameters of the scoring: the ``[bounds]`` table.

Pure data, validated once by the scenario loader (``contract.scenario``). What each bound
measures is ``harness.metrics``'s business.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Bounds:
    """``[bounds]``: what the run is scored against; None means "not scored"."""

    tracking_error_max: float | None = field(default=None, metadata={"gt": 0.0})  # m
    formation_error_max: float | None = field(default=None, metadata={"gt": 0.0})  # m

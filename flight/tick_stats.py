"""What the flight accumulates at the control rate for the flyability scores (not the 10 Hz log).

Per control tick the kernel (``flight.loop_kernel.tally``) folds in the rotor ctrl the
controller asked for (before MuJoCo clamps it to the rotor limits) and each body's
R22 = cos(roll) cos(pitch) = the cosine of its tilt, giving per UAV:

- ``clipped_ticks``: ticks where some rotor's ctrl lies outside its limits (it was clipped);
- ``tilt_max``: rad, the largest tilt, arccos(min R22);
- ``thrust_margin_min``: the least (available - commanded total thrust) / weight, the thrust
  being gain ctrl + bias of the true rotors (``thrust_scale``, e.g. 1 + thrust_error).

The scoring stage scores them (``scoring.flyability``) from ``flight.npz``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["StatsRecord", "TickStats"]


class StatsRecord(NamedTuple):
    """What the kernel's ``tally`` reads (``TickStats.record``)."""

    lo: np.ndarray  # (4,) the rotors' ctrl limits
    hi: np.ndarray  # (4,)
    thrust_per_ctrl: np.ndarray  # (4,) N per unit ctrl of the true rotors
    thrust_bias: float  # N, the rotors' total thrust at ctrl 0


class TickStats:
    """The accumulators (``flight.loop_kernel.tally`` updates them, per chunk of ticks) and
    the figures they give."""

    def __init__(self, frame, u: int, *, thrust_scale=1.0, weight: float) -> None:
        self._frame, self._scale = frame, float(thrust_scale)
        self._avail = float(frame.max_thrust) * thrust_scale
        self._weight = float(weight)
        self.clipped = np.zeros(u)  # ticks where a rotor ctrl was clipped
        self.min_r22 = np.ones(u)
        self.top = np.full(u, -np.inf)  # N, the chunk's largest commanded total thrust
        self.max_command = np.full(u, -np.inf)  # N, the flight's

    def record(self) -> StatsRecord:
        frame, scale = self._frame, self._scale
        return StatsRecord(
            lo=np.ascontiguousarray(frame.ctrl_range[:, 0], float),
            hi=np.ascontiguousarray(frame.ctrl_range[:, 1], float),
            thrust_per_ctrl=np.asarray(frame.thrust_per_ctrl, float) * scale,
            thrust_bias=float(np.sum(frame.thrust_bias)) * scale,
        )

    def start_chunk(self) -> None:
        self.top[:] = -np.inf

    def end_chunk(self) -> None:
        """The chunk's largest command folded in (a NaN chunk leaves it as it was)."""
        np.fmax(self.max_command, self.top, out=self.max_command)

    @property
    def clipped_ticks(self) -> np.ndarray:
        """(U,) int."""
        return self.clipped.astype(np.int64)

    @property
    def tilt_max(self) -> np.ndarray:
        """(U,) rad."""
        return np.arccos(np.clip(self.min_r22, -1.0, 1.0))

    @property
    def thrust_margin_min(self) -> np.ndarray:
        """(U,) 1, (available - largest commanded total thrust) / weight."""
        return (self._avail - self.max_command) / self._weight

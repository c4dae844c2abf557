"""What the planner's loop produced (``Trace``), and the buffers it is written into step by step."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .guide import GuidePath


class LoopError(RuntimeError):
    """A failure inside the loop: (message, UAV index, time s, position (3,))."""

    def __init__(self, message: str, uav: int, time: float, where: np.ndarray):
        super().__init__(message)
        self.uav, self.time, self.where = uav, time, where


@dataclass(frozen=True)
class Trace:
    """What the loop produced: the arrays of ``planner.api.Plan`` plus diagnostics."""

    t: np.ndarray  # (N,) s
    p: np.ndarray  # (U, N, 3) m
    v: np.ndarray  # (U, N, 3) m/s
    a: np.ndarray  # (U, N, 3) m/s^2
    target: np.ndarray  # (U, N, 3) m
    raw_target: np.ndarray  # (U, N, 3) m, T*_i before it was moved out of obstacles
    influence: np.ndarray  # (U, N) bool
    reached: bool
    settled: bool
    guide: GuidePath
    hard_events: int  # last-resort position projections (planner.kernel_hard.integrate)
    queries: int  # terrain nearest-point queries (planner.compiled)
    zone_queries: int = 0  # steps that queried a zone's closed form (planner.kernel)


class Recorder:
    """Buffers for at most ``n_max`` steps of U UAVs, step axis first while written."""

    def __init__(self, n_max: int, n_uav: int):
        self.p = np.empty((n_max, n_uav, 3))
        self.v, self.a = np.empty_like(self.p), np.empty_like(self.p)
        self.target, self.raw = np.empty_like(self.p), np.empty_like(self.p)
        self.influence = np.zeros((n_max, n_uav), bool)

    def record(self, k: int, p, v, a, target, raw, influence) -> None:
        """Step k: (U, 3) arrays p m, v m/s, a m/s^2, target and raw target m; (U,) bool."""
        self.p[k], self.v[k], self.a[k] = p, v, a
        self.target[k], self.raw[k], self.influence[k] = target, raw, influence

    def trace(self, n: int, dt: float, **diagnostics) -> Trace:
        """The first n steps, UAV axis first; ``diagnostics``: Trace's remaining fields."""
        return Trace(
            t=np.arange(n) * dt,
            p=uav_axis_first(self.p[:n]),
            v=uav_axis_first(self.v[:n]),
            a=uav_axis_first(self.a[:n]),
            target=uav_axis_first(self.target[:n]),
            raw_target=uav_axis_first(self.raw[:n]),
            influence=self.influence[:n].T.copy(),
            **diagnostics,
        )


def uav_axis_first(a: np.ndarray) -> np.ndarray:
    """(N, U, ...) -> a contiguous (U, N, ...)."""
    return np.ascontiguousarray(np.swapaxes(a, 0, 1))

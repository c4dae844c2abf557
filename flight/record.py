"""The logged flight (SPEC.md ``flight.npz``): what ``flight.loop.fly`` returns and saves."""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from contract.atomic import save_npz

__all__ = ["Flight"]


@dataclass(frozen=True, eq=False)
class Flight:
    """The logged flight, every log_dt, UAV axis first (SPEC.md ``flight.npz``)."""

    t: np.ndarray  # (M,) s
    names: tuple[str, ...]  # (U,)
    p: np.ndarray  # (U, M, 3) m, MuJoCo body position, world ENU
    v: np.ndarray  # (U, M, 3) m/s, body linear velocity, world ENU
    rpy: np.ndarray  # (U, M, 3) rad, roll pitch yaw (ZYX) of the body
    rotor_speed: np.ndarray  # (U, M, 4) rad/s (NaN if the model gives no thrust coefficient)
    ref_p: np.ndarray  # (U, M, 3) m, the reference fed to the controller at that step
    ref_v: np.ndarray  # (U, M, 3) m/s
    crash_time: np.ndarray  # (U,) s, NaN if no crash
    crash_reason: tuple[str, ...]  # (U,) "" if none, else "terrain contact", "flip", ...

    def save(self, path: str | Path) -> None:
        """Write ``flight.npz`` (atomically) with exactly the fields' names as keys."""
        arrays = {f.name: getattr(self, f.name) for f in fields(self)}
        arrays["names"] = np.array(self.names, dtype=str)
        arrays["crash_reason"] = np.array(self.crash_reason, dtype=str)
        save_npz(path, **arrays)

    @classmethod
    def load(cls, path: str | Path) -> Flight:
        with np.load(path, allow_pickle=False) as z:
            data = {f.name: z[f.name] for f in fields(cls)}
        data["names"] = tuple(str(n) for n in data["names"])
        data["crash_reason"] = tuple(str(r) for r in data["crash_reason"])
        return cls(**data)

    def tracking_error(self) -> np.ndarray:
        """(U, M) m, |p - ref_p|."""
        return np.linalg.norm(self.p - self.ref_p, axis=-1)

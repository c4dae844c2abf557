"""The disturbances of one flight (``scenario.disturbances``): the true plant, sensing, wind.

All zero by default, when the flight skips these code paths entirely, so a zero disturbance is
bit-identical to none. Wind (``flight.wind``) is the force K w; mass, inertia and thrust
errors scale the true model (the controller keeps the nominal values); start jitter is drawn
from stream "jitter" by the loop. The sensing keys (``noise_*``, ``latency``) are read by
``flight.plant.sensing_of``.
"""

from __future__ import annotations

from dataclasses import fields
from typing import NamedTuple

import mujoco
import numpy as np

from .wind import MIN_AIRSPEED, gust_start

__all__ = ["Disturber", "WindRecord", "calm", "is_disturbed", "perturb_model"]


_SENSING = ("noise_position", "noise_velocity", "noise_attitude", "noise_rate", "latency")


def is_disturbed(dist) -> bool:
    """Whether any disturbance of the true plant or the wind is non-zero (gust_length is a
    scale, not a disturbance; the sensing keys are ``flight.plant``'s)."""
    return any(
        np.any(np.asarray(getattr(dist, f.name)) != 0)
        for f in fields(dist)
        if f.name != "gust_length" and f.name not in _SENSING
    )


class WindRecord(NamedTuple):
    """What the flight's kernels read of the wind (``Disturber.record``, ``calm``)."""

    windy: bool  # the wind's code path runs
    steady: np.ndarray  # (3,) m/s
    drag: np.ndarray  # (3,) N s/m, the airframe's K: the force is K w
    gust_sigma: float  # m/s
    gust_length: float  # m
    min_airspeed: float  # m/s, the floor of the gust filter's airspeed


def calm() -> WindRecord:
    """The record of no wind (its code path skipped)."""
    return WindRecord(False, np.zeros(3), np.zeros(3), 0.0, 1.0, MIN_AIRSPEED)


class Disturber:
    """The wind of one flight (only built when a disturbance is non-zero; sensing is
    ``flight.plant``'s): its constants, its stream (the scenario's "wind") and the gusts'
    first state. The gust filter itself is ``flight.tick_kernel.gust``."""

    def __init__(self, scenario, u: int, frame) -> None:
        dist = scenario.disturbances
        self.dist = dist
        self.wind_rng = scenario.rng("wind")
        self.steady = np.asarray(dist.wind, float)
        self.drag = np.asarray(frame.drag, float)
        self.gust = gust_start(self.wind_rng, u, dist.gust_sigma)

    def record(self) -> WindRecord:
        return WindRecord(
            windy=True,
            steady=np.ascontiguousarray(self.steady, float),
            drag=np.ascontiguousarray(self.drag, float),
            gust_sigma=float(self.dist.gust_sigma),
            gust_length=float(self.dist.gust_length),
            min_airspeed=MIN_AIRSPEED,
        )

    def draw(self, out: np.ndarray) -> None:
        """Standard normal draws into out (K, U, 3), in the stream's order."""
        self.wind_rng.standard_normal(out=out)


def perturb_model(m: mujoco.MjModel, idx, dist) -> None:
    """The true plant: scale mass, inertia and rotor gear (the controller keeps nominal ones)."""
    m.body_mass[idx.body] *= 1.0 + dist.mass_error
    m.body_inertia[idx.body] *= 1.0 + dist.inertia_error
    m.actuator_gear[idx.actuator.ravel()] *= 1.0 + dist.thrust_error
    d = mujoco.MjData(m)
    mujoco.mj_setConst(m, d)  # derived constants (subtree masses, ...) of the new masses

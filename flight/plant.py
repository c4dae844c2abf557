"""The realistic plant's flight-side parts: the state estimate the controller reads and the
rotor drag (``[flight] plant = "realistic"``, the default; ``"ideal"`` runs none of this).

The rotor lag is MuJoCo's (``mjcf.scene.add_rotor_lag``: actuator dynamics, no Python cost).

Sensing: the controller reads truth delayed and with white noise, drawn once per
control tick for all UAVs from the scenario's stream "noise" (one (U, 12) draw):
position and velocity ``latency`` s old (GNSS, rounded to whole control periods), attitude and
body rates current (the IMU) -- each with its own std. The default controller predicts the
position forward by the latency with the velocity it reads (``predict``: at 2 m/s, 20 ms of
latency is otherwise a 4 cm lag); the paper mode reads the delayed values as they are. The keys are ``[disturbances] noise_*``
and ``latency``; left out (None) they take the plant's level (``sensing_of``):

realistic: an RTK-GNSS/INS (fixed RTK: 1-2 cm horizontal, 2-3 cm vertical position; Doppler
    velocity 2-5 cm/s; output 10-20 ms late) and a tactical-grade IMU (roll and pitch to
    0.05 deg; gyro angle random walk 0.1-0.3 deg/sqrt(h), 3e-4 to 1e-3 rad/s at 100 Hz, plus
    airframe vibration): 0.02 m, 0.03 m/s, 0.001 rad, 0.002 rad/s, 0.02 s;
ideal: all 0 (the true state, as read from MjData).

Rotor drag: -m k (R^T v_air) per body axis, k = the model's ``rotor_drag`` (1/s, its source in
the model file), v_air = v - wind, applied each control tick beside the wind. Only on the
realistic plant and only for a model that gives ``rotor_drag``.

``Plant`` holds these constants and builds the kernels' ``PlantRecord``; ``Estimator`` owns
the noise stream and the latency ring's first state. The arithmetic is the kernels'
(``flight.tick_kernel.sense``, ``drag``, ``torque``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .state_views import StateViews

__all__ = ["REALISTIC_SENSING", "Estimator", "Plant", "PlantRecord", "Sensing", "sensing_of"]

REALISTIC_SENSING = {  # the realistic plant's sensing (module doc)
    "noise_position": 0.02,  # m
    "noise_velocity": 0.03,  # m/s
    "noise_attitude": 0.001,  # rad
    "noise_rate": 0.002,  # rad/s
    "latency": 0.02,  # s
}


@dataclass(frozen=True)
class Sensing:
    """What the controller reads: noise std per channel and the position/velocity latency."""

    position: float = 0.0  # m
    velocity: float = 0.0  # m/s
    attitude: float = 0.0  # rad
    rate: float = 0.0  # rad/s
    latency: float = 0.0  # s

    @property
    def active(self) -> bool:
        return any(v > 0 for v in (self.position, self.velocity, self.attitude, self.rate)) or (
            self.latency > 0
        )


def sensing_of(scenario) -> Sensing:
    """The scenario's sensing: ``[disturbances]`` where given, else the plant's level."""
    dist, realistic = scenario.disturbances, scenario.flight.plant == "realistic"

    def value(key: str) -> float:
        given = getattr(dist, key)
        if given is not None:
            return float(given)
        return REALISTIC_SENSING[key] if realistic else 0.0

    return Sensing(
        position=value("noise_position"),
        velocity=value("noise_velocity"),
        attitude=value("noise_attitude"),
        rate=value("noise_rate"),
        latency=value("latency"),
    )


class PlantRecord(NamedTuple):
    """What the flight's kernels read of the plant (``Plant.record``)."""

    noisy: bool  # the controller reads the sensed state (else the truth)
    lead: float  # s, the position predicted forward by the latency (0: not)
    sigma_position: float  # m, noise std
    sigma_velocity: float  # m/s
    sigma_attitude: float  # rad
    sigma_rate: float  # rad/s
    dragged: bool  # rotor drag on
    drag_gain: np.ndarray  # (3,) N s/m, -m k per body axis
    com: np.ndarray  # (3,) m, the centre of mass from the free joint's anchor, body frame


@dataclass(frozen=True, eq=False)
class Plant:
    """The flight-side plant of one flight: its sensing at control period dt (the position
    predicted over the latency where ``predict``), the rotor drag k (1/s per body axis, or
    None) of an airframe of ``mass`` kg, and the airframe's centre of mass (``com``)."""

    sensing: Sensing
    dt: float  # s
    predict: bool = False
    mass: float = 1.0  # kg
    rotor_drag: tuple | None = None  # (3,) 1/s
    com: tuple = (0.0, 0.0, 0.0)  # m

    @property
    def lag(self) -> int:
        """The latency in control ticks (0 when the sensing is off)."""
        if not self.sensing.active:
            return 0
        return max(0, round(self.sensing.latency / self.dt))

    def record(self) -> PlantRecord:
        s, lag = self.sensing, self.lag
        gain = np.zeros(3)
        if self.rotor_drag is not None:
            gain = -self.mass * np.asarray(self.rotor_drag, float).reshape(3)
        return PlantRecord(
            noisy=s.active,
            lead=float(lag * self.dt) if self.predict and lag else 0.0,
            sigma_position=float(s.position),
            sigma_velocity=float(s.velocity),
            sigma_attitude=float(s.attitude),
            sigma_rate=float(s.rate),
            dragged=self.rotor_drag is not None,
            drag_gain=np.ascontiguousarray(gain, float),
            com=np.ascontiguousarray(self.com, float),
        )


class Estimator:
    """The sensing's stream (the scenario's "noise") and the latency ring's first state: the
    truth of the start, at rest, for each of the lag + 1 ticks the ring holds."""

    def __init__(self, lag: int, uavs: StateViews, rng: np.random.Generator) -> None:
        self.rng = rng
        self.ring = np.zeros((lag + 1, uavs.n, 6))  # per tick: true position, velocity
        self.ring[:, :, :3] = uavs.pos
        self.ring[:, :, 3:] = uavs.vel

    def draw(self, out: np.ndarray) -> None:
        """Standard normal draws into out (K, U, 12), in the stream's order."""
        self.rng.standard_normal(out=out)

"""Parameters of the flight and the scoring: the ``[flight]`` and ``[bounds]`` tables.

Pure data, validated once by the scenario loader (``uavform.scenario``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal


@dataclass(frozen=True)
class FlightParams:
    """``[flight]``: physics and control rates, the quadrotor model, the controller mode."""

    quadrotor: str = "os4"  # a built-in parameter set ("os4", "os4_x"), or an MJCF path
    physics_dt: float = field(default=0.002, metadata={"gt": 0.0})  # s, MuJoCo timestep
    control_dt: float = field(default=0.01, metadata={"gt": 0.0})  # s, controller period (100 Hz)
    log_dt: float = field(default=0.1, metadata={"gt": 0.0})  # s, period of the flight.npz samples
    controller: Literal["default", "paper"] = "default"  # see harness.control


@dataclass(frozen=True)
class Bounds:
    """``[bounds]``: what the run is scored against; None means "not scored"."""

    tracking_error_max: float | None = field(default=None, metadata={"gt": 0.0})  # m
    formation_error_max: float | None = field(default=None, metadata={"gt": 0.0})  # m


@dataclass(frozen=True)
class Disturbances:
    """``[disturbances]``: perturbations of one flight (all zero by default: the paper's case).

    Wind is a force on each body, ``F = drag_K * (w - v)`` per axis (the airframe's linear drag
    of Eq. 27 acting on the air-relative velocity), with w = steady wind + Dryden gusts.
    """

    wind: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m/s, steady wind, world ENU
    gust_sigma: float = field(default=0.0, metadata={"ge": 0.0})  # m/s, rms of each gust axis
    gust_length: float = field(default=200.0, metadata={"gt": 0.0})  # m, Dryden length scale
    mass_error: float = field(default=0.0, metadata={"gt": -1.0})  # fraction, true = nominal*(1+e)
    inertia_error: float = field(default=0.0, metadata={"gt": -1.0})  # fraction
    thrust_error: float = field(default=0.0, metadata={"gt": -1.0})  # fraction of b (and d)
    noise_position: float = field(default=0.0, metadata={"ge": 0.0})  # m, sensor noise std
    noise_velocity: float = field(default=0.0, metadata={"ge": 0.0})  # m/s
    noise_attitude: float = field(default=0.0, metadata={"ge": 0.0})  # rad
    start_jitter: float = field(default=0.0, metadata={"ge": 0.0})  # m, std of start offsets


@dataclass(frozen=True)
class CampaignParams:
    """``[campaign]``: how each run of a campaign draws its ``Disturbances`` from its seed.

    Each run i gets seed ``seed + i``; every value is drawn uniformly in its [low, high] range
    (a range of equal ends is a fixed value); the wind direction is uniform in the horizontal.
    """

    wind_speed: tuple[float, float] = (0.0, 0.0)  # m/s, steady horizontal wind speed
    gust_sigma: tuple[float, float] = (0.0, 0.0)  # m/s
    mass_error: tuple[float, float] = (0.0, 0.0)  # fraction
    inertia_error: tuple[float, float] = (0.0, 0.0)  # fraction
    thrust_error: tuple[float, float] = (0.0, 0.0)  # fraction
    noise_position: tuple[float, float] = (0.0, 0.0)  # m
    noise_velocity: tuple[float, float] = (0.0, 0.0)  # m/s
    noise_attitude: tuple[float, float] = (0.0, 0.0)  # rad
    start_jitter: tuple[float, float] = (0.0, 0.0)  # m
    timeout: float = field(default=1800.0, metadata={"gt": 0.0})  # s wall time per run

"""The disturbances of one flight (``scenario.disturbances``): the true plant, sensing, wind.

All zero by default, when the flight skips these code paths entirely, so a zero disturbance is
bit-identical to none. Wind (``flight.wind``) is ``xfrc_applied`` = K w; mass, inertia and thrust
errors scale the true model (the controller keeps the nominal values); sensor noise acts on the
position, velocity and attitude the controller reads (stream "noise"); start jitter is drawn
from stream "jitter" by the loop.
"""

from __future__ import annotations

from dataclasses import fields

import mujoco
import numpy as np

from .state_views import StateViews
from .wind import gust_start, gust_step

__all__ = ["Disturber", "is_disturbed", "perturb_model"]


def is_disturbed(dist) -> bool:
    """Whether any disturbance is non-zero (gust_length is a scale, not a disturbance)."""
    return any(
        np.any(np.asarray(getattr(dist, f.name)) != 0)
        for f in fields(dist)
        if f.name != "gust_length"
    )


class Disturber:
    """Sensor noise and wind for one flight (only built when a disturbance is non-zero)."""

    def __init__(self, scenario, uavs: StateViews, frame, dt: float) -> None:
        dist, u = scenario.disturbances, uavs.n
        self.uavs, self.dist, self.dt = uavs, dist, dt
        self.noise = dist.noise_position > 0 or dist.noise_velocity > 0 or dist.noise_attitude > 0
        self.noise_rng = scenario.rng("noise")
        self.qpos = uavs.qpos.copy()  # what the controller reads: measured states
        self.qvel = uavs.qvel.copy()
        self.cos_tilt = np.ones(u)
        self.wind_rng = scenario.rng("wind")
        self.steady = np.asarray(dist.wind, float)
        self.drag = np.asarray(frame.drag, float)
        self.gust = gust_start(self.wind_rng, u, dist.gust_sigma)
        self.air = np.zeros((u, 3))

    def measure(self, fast) -> None:
        """Noisy copies of position and velocity, noisy attitude in ``fast``."""
        dist, uavs, u = self.dist, self.uavs, self.uavs.n
        n = self.noise_rng.standard_normal((3, u, 3))
        np.copyto(self.qpos, uavs.qpos)
        np.copyto(self.qvel, uavs.qvel)
        self.qpos[:, :3] += dist.noise_position * n[0]
        self.qvel[:, :3] += dist.noise_velocity * n[1]
        fast.meas += dist.noise_attitude * n[2, :, :2].T
        fast.yaw += dist.noise_attitude * n[2, :, 2]
        np.multiply(np.cos(fast.meas[0]), np.cos(fast.meas[1]), out=self.cos_tilt)

    def wind(self, crashed: np.ndarray) -> None:
        """Advance the gusts at each UAV's airspeed; apply K w as xfrc_applied."""
        dist = self.dist
        np.subtract(self.uavs.vel, self.steady, out=self.air)
        self.air -= self.gust
        gust_step(
            self.gust,
            self.wind_rng.standard_normal(self.gust.shape),
            np.linalg.norm(self.air, axis=1),
            dt=self.dt,
            sigma=dist.gust_sigma,
            length=dist.gust_length,
        )
        self.uavs.xfrc[:, :3] = self.drag * (self.steady + self.gust)
        self.uavs.xfrc[crashed, :3] = 0.0


def perturb_model(m: mujoco.MjModel, idx, dist) -> None:
    """The true plant: scale mass, inertia and rotor gear (the controller keeps nominal ones)."""
    m.body_mass[idx.body] *= 1.0 + dist.mass_error
    m.body_inertia[idx.body] *= 1.0 + dist.inertia_error
    m.actuator_gear[idx.actuator.ravel()] *= 1.0 + dist.thrust_error
    d = mujoco.MjData(m)
    mujoco.mj_setConst(m, d)  # derived constants (subtree masses, ...) of the new masses

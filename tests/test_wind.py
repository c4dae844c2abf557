"""The gust filter (``flight.tick_kernel.gust``) against its closed form: a Gauss-Markov process
of known variance and correlation time."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit
from test_kernel_flight import records

from flight import tick_kernel as tk
from flight.disturbances import WindRecord
from flight.wind import MIN_AIRSPEED, gust_start


@njit
def gust_series(mj, wind, gusts, draws, dt, out):
    """Every UAV's gusts over the ticks of draws (K, U, 3), into out (K, U, 3)."""
    for j in range(draws.shape[0]):
        for i in range(gusts.shape[0]):
            tk.gust(mj.qvel, mj.qfrc, wind, gusts, draws, dt, i, j, False)
        out[j] = gusts


def test_gusts_have_the_chosen_rms_and_correlation():
    rng = np.random.default_rng(11)
    sigma, length, dt, speed = 2.0, 20000.0, 0.01, 1000.0  # V / L as 10 m/s over 200 m
    u, n = 400, 2000
    wind = WindRecord(True, np.zeros(3), np.full(3, 0.05), sigma, length, MIN_AIRSPEED)
    mj = records(u)[0]
    mj.qvel[:, 0] = speed  # the airspeed: speed less the gust, within 0.5 %
    gusts = gust_start(rng, u, sigma)
    series = np.empty((n, u, 3))
    gust_series(mj, wind, gusts, rng.standard_normal((n, u, 3)), dt, series)
    # Stationary from the first step: std sigma (2400 x 2000 correlated samples: ~1 % error).
    assert series.std() == pytest.approx(sigma, rel=0.03)
    # Autocorrelation at lag j is exp(-V j dt / L).
    for lag in (10, 100, 300):
        r = np.mean(series[lag:] * series[:-lag]) / np.mean(series**2)
        assert r == pytest.approx(np.exp(-speed * lag * dt / length), abs=0.03)
    np.testing.assert_allclose(mj.qfrc[:, :3], 0.05 * series[-1])  # the force K w


def test_hovering_uav_sees_gusts_change_at_the_floor_airspeed():
    rng = np.random.default_rng(1)
    wind = WindRecord(True, np.zeros(3), np.full(3, 0.05), 1.0, 50.0, MIN_AIRSPEED)
    mj = records(1)[0]
    gusts = np.full((1, 3), 1e-3)  # an airspeed of 1.7 mm/s: floored
    gust_series(mj, wind, gusts, np.zeros((1, 1, 3)), 0.1, np.zeros((1, 1, 3)))
    np.testing.assert_allclose(gusts, 1e-3 * np.exp(-MIN_AIRSPEED * 0.1 / 50.0))
    assert gust_start(rng, 3, 0.0).tolist() == [[0.0] * 3] * 3

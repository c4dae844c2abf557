"""The gust filter against its closed form: a Gauss-Markov process of known variance and
correlation time."""

from __future__ import annotations

import numpy as np
import pytest

from flight.wind import MIN_AIRSPEED, gust_start, gust_step


def test_gusts_have_the_chosen_rms_and_correlation():
    rng = np.random.default_rng(11)
    sigma, length, dt, speed = 2.0, 200.0, 0.01, 10.0
    u, n = 400, 2000
    gust = gust_start(rng, u, sigma)
    airspeed = np.full(u, speed)
    series = np.empty((n, u, 3))
    for k in range(n):
        series[k] = gust_step(
            gust, rng.standard_normal((u, 3)), airspeed, dt=dt, sigma=sigma, length=length
        )
    # Stationary from the first step: std sigma (2400 x 2000 correlated samples: ~1 % error).
    assert series.std() == pytest.approx(sigma, rel=0.03)
    # Autocorrelation at lag j is exp(-V j dt / L).
    for lag in (10, 100, 300):
        r = np.mean(series[lag:] * series[:-lag]) / np.mean(series**2)
        assert r == pytest.approx(np.exp(-speed * lag * dt / length), abs=0.03)


def test_hovering_uav_sees_gusts_change_at_the_floor_airspeed():
    rng = np.random.default_rng(1)
    gust = np.ones((1, 3))
    gust_step(gust, np.zeros((1, 3)), np.zeros(1), dt=0.1, sigma=1.0, length=50.0)
    np.testing.assert_allclose(gust, np.exp(-MIN_AIRSPEED * 0.1 / 50.0))
    assert gust_start(rng, 3, 0.0).tolist() == [[0.0] * 3] * 3

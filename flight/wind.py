"""Wind: a steady wind plus Dryden-like gusts, as a force on each airframe.

Gusts, per world axis and per UAV, are a first-order (exponentially correlated) shaping filter
driven by white noise, the first-order form of the Dryden model: with airspeed V and length
scale L the gust is a Gauss-Markov process of standard deviation sigma and correlation time
L / V, discretised exactly over a step dt:

    w(k+1) = a w(k) + sigma sqrt(1 - a^2) n(k),    a = exp(-V dt / L),    n ~ N(0, 1).

The airspeed is floored at ``MIN_AIRSPEED`` so that a hovering UAV still sees gusts change.
The force on a body is the linear drag of Eq. 27 on the air-relative velocity,
K (w - v) per axis; the flight's joint damping already supplies -K v, so the loop adds K w
as an applied force. The filter's step is ``flight.tick_kernel.gust``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["MIN_AIRSPEED", "gust_start"]

MIN_AIRSPEED = 1.0  # m/s, floor of V in the gust filter (hover)


def gust_start(rng: np.random.Generator, n_uav: int, sigma: float) -> np.ndarray:
    """(U, 3) m/s, gusts drawn from the stationary distribution N(0, sigma^2)."""
    return sigma * rng.standard_normal((n_uav, 3))

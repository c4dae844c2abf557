"""The limits a run is judged against where ``[bounds]`` leaves one out: the paper's claims."""

from __future__ import annotations

__all__ = ["default_bounds", "excuse_radii", "has_obstacles", "limit_of"]

FORMATION_DEFAULT_FLAT = 2.0  # m, the paper's claim for the no-obstacle case (Fig. 13)
FORMATION_DEFAULT_OBSTACLES = 8.0  # m, the paper's claim with terrain and zones (Fig. 18)
TRACKING_DEFAULT = 2.0  # m, the paper's claim (Fig. 14)
EXCUSED_SHARE_DEFAULT = 0.5  # at most half of the mission excused
FORMATION_TIME_SHARE_DEFAULT = 0.5  # formed within the first half of the mission
LIMIT_TOLERANCE = 1e-6  # relative slack on the hard limits (float rounding)
# The exclusion radii where [bounds] leaves them out, in multiples of [limits] separation: they
# scale with the scenario (4 x 20 m = 80 m, the paper's repulsion range), never with a planner
EXCUSE_OBSTACLE_PER_SEPARATION = 4.0
EXCUSE_UAV_PER_SEPARATION = 2.0


def has_obstacles(scenario) -> bool:
    return bool(scenario.zones) or scenario.terrain.kind != "flat"


def default_bounds(scenario) -> dict[str, float]:
    """The bounds used when ``[bounds]`` leaves one out, by ``[bounds]`` key."""
    return {
        "tracking_error_max": TRACKING_DEFAULT,
        "formation_error_max": (
            FORMATION_DEFAULT_OBSTACLES if has_obstacles(scenario) else FORMATION_DEFAULT_FLAT
        ),
        "formation_excused_share": EXCUSED_SHARE_DEFAULT,
        "formation_time_share": FORMATION_TIME_SHARE_DEFAULT,
    }


def limit_of(scenario, key: str) -> float:
    """The limit in force for a default bound (a ``[bounds]`` key): the scenario's, else the
    default."""
    given = getattr(scenario.bounds, key)
    return default_bounds(scenario)[key] if given is None else given


def excuse_radii(scenario) -> tuple[float, float]:
    """(m, m): the obstacle and the UAV exclusion radii in force, ``[bounds] excuse_obstacle``
    and ``excuse_uav`` or their defaults (multiples of ``[limits] separation``)."""
    b, sep = scenario.bounds, scenario.limits.separation
    obstacle = (
        EXCUSE_OBSTACLE_PER_SEPARATION * sep if b.excuse_obstacle is None else b.excuse_obstacle
    )
    uav = EXCUSE_UAV_PER_SEPARATION * sep if b.excuse_uav is None else b.excuse_uav
    return float(obstacle), float(uav)

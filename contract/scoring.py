"""Parameters of the scoring: the ``[bounds]`` table.

Pure data, validated once by the scenario loader (``contract.scenario``). What each bound
measures is the ``scoring`` stage's business (``scoring.rigid``'s for the formation). These
radii and tolerances belong to the scorer, never to a planner: a plug-in planner has none.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .ranges import DISTANCE, DURATION, FRACTION, LENGTH, WAIT, Range

# fraction: a share that must be positive
SHARE = Range("fraction", FRACTION.why, gt=0.0, le=1.0)
TILT = Range("rad", "a tilt is at most half a turn", gt=0.0, le=math.pi)
# ratio: thrust margins in weights; multirotors' thrust is under 20 weights
THRUST_MARGIN = Range("ratio", "multirotors' thrust is under 20 weights", ge=-100.0, le=100.0)


@dataclass(frozen=True)
class Bounds:
    """``[bounds]``: what the run is scored against; None means "the default" (see
    ``scoring.limits.default_bounds``) for the default bounds, "not scored" for the optional."""

    # largest |flown - planned position| of any UAV; None: 2 m (the paper's claim)
    tracking_error_max: float | None = field(default=None, metadata={"range": LENGTH})
    # |wingman - rigid Eq. 8 slot| once formed, outside the excused steps; planned and flown;
    # None: the paper's claim, 2 m (8 m with terrain or zones)
    formation_error_max: float | None = field(default=None, metadata={"range": LENGTH})

    # The harness's forming test: formed at the first time the wingman stays within
    # formed_within of its rigid slot for formed_hold; scored from the end of that hold.

    # a wingman is formed once it stays this close to its rigid slot for formed_hold
    formed_within: float = field(default=1.0, metadata={"range": LENGTH})
    # how long a wingman must stay within formed_within to be formed
    formed_hold: float = field(default=10.0, metadata={"range": WAIT})

    # Exclusions (Chen et al. 2014, Remark 1), decided from geometry: a step is excused while the
    # slot or the wingman is within excuse_obstacle of an obstacle (the paper's repulsion range),
    # within excuse_uav of another UAV, or the slot leaves the box.

    # a step is excused while the slot or the wingman is this close to an obstacle;
    # None: 4x [limits] separation (80 m at the paper's 20 m, its repulsion range)
    excuse_obstacle: float | None = field(default=None, metadata={"range": DISTANCE})
    # ... or the wingman this close to another UAV; None: twice [limits] separation
    excuse_uav: float | None = field(default=None, metadata={"range": DISTANCE})
    # a stall: this long without progress (the leader's least distance to go, the way round the
    # obstacles, shrinks by under arrival_within, no wingman's least distance to its slot by
    # formed_within) while the leader is not at the target
    stall_time: float = field(default=60.0, metadata={"range": DURATION})
    # the leader has arrived when its last planned position is this close to the target
    arrival_within: float = field(default=1.0, metadata={"range": LENGTH})

    # Default bounds with a default limit (None: the default stated beside each).

    # at most this share of a wingman's scored time (the end of its forming hold to the end of
    # the mission) excused, for the worst wingman; None: 0.5
    formation_excused_share: float | None = field(default=None, metadata={"range": FRACTION})
    # of the mission time: the largest formation_time allowed; None: 0.5
    formation_time_share: float | None = field(default=None, metadata={"range": SHARE})

    # Optional bounds: scored only when given.

    # the largest time a wingman may take to form (instead of formation_time_share)
    formation_time: float | None = field(default=None, metadata={"range": DURATION})
    # 95th percentile of the planned formation error, the worst wingman's own
    formation_error_p95: float | None = field(default=None, metadata={"range": LENGTH})
    # root mean square of the planned formation error, the worst wingman's own
    formation_error_rms: float | None = field(default=None, metadata={"range": LENGTH})
    # formation_error_p95 of the flight (flown wingman against the flown leader)
    flown_formation_error_p95: float | None = field(default=None, metadata={"range": LENGTH})
    # formation_error_rms of the flight
    flown_formation_error_rms: float | None = field(default=None, metadata={"range": LENGTH})
    # largest translation- and rotation-invariant shape error of the plan once every wingman
    # has formed (no exclusions)
    formation_shape_error_max: float | None = field(default=None, metadata={"range": LENGTH})
    # formation_shape_error_max of the flight
    flown_formation_shape_error_max: float | None = field(default=None, metadata={"range": LENGTH})
    # at least this share of the samples after the hold within formation_error_max's
    # limit (excused ones included)
    formation_time_in_bound: float | None = field(default=None, metadata={"range": FRACTION})

    # Flyability (scoring.flyability), scored only where given except tracking_error_stable_max,
    # which defaults to 1 m on scenarios with obstacles (the paper's "stable flight" claim).

    # 95th percentile of the tracking error |p - ref_p| over the logged samples
    tracking_error_p95: float | None = field(default=None, metadata={"range": LENGTH})
    # tracking error outside the first 10 s and 5 s after the reference accelerates > 2 m/s^2;
    # None: 1 m with terrain or zones, else not scored
    tracking_error_stable_max: float | None = field(default=None, metadata={"range": LENGTH})
    # the share of control ticks where some rotor's command lay outside its limits
    rotor_saturation_share: float | None = field(default=None, metadata={"range": FRACTION})
    tilt_max: float | None = field(default=None, metadata={"range": TILT})  # largest tilt of a UAV
    # lower bound of the least (available - commanded total thrust) / weight
    thrust_margin_min: float | None = field(default=None, metadata={"range": THRUST_MARGIN})

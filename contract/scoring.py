"""Parameters of the scoring: the ``[bounds]`` table.

Pure data, validated once by the scenario loader (``contract.scenario``). What each bound
measures is the ``scoring`` stage's business (``scoring.rigid``'s for the formation). These
radii and tolerances belong to the scorer, never to a planner: a plug-in planner has none.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Bounds:
    """``[bounds]``: what the run is scored against; None means "the default" (see
    ``scoring.limits.default_bounds``) for the default bounds, "not scored" for the optional."""

    # m, largest |flown - planned position| of any UAV; None: 2 m (the paper's claim)
    tracking_error_max: float | None = field(default=None, metadata={"gt": 0.0})
    # m, |wingman - rigid Eq. 8 slot| once formed, outside the excused steps; planned and flown;
    # None: the paper's claim, 2 m (8 m with terrain or zones)
    formation_error_max: float | None = field(default=None, metadata={"gt": 0.0})

    # The harness's forming test: formed at the first time the wingman stays within
    # formed_within of its rigid slot for formed_hold; scored from the end of that hold.

    # m, a wingman is formed once it stays this close to its rigid slot for formed_hold
    formed_within: float = field(default=1.0, metadata={"gt": 0.0})
    # s, how long a wingman must stay within formed_within to be formed
    formed_hold: float = field(default=10.0, metadata={"ge": 0.0})

    # Exclusions (Chen et al. 2014, Remark 1), decided from geometry: a step is excused while the
    # slot or the wingman is within excuse_obstacle of an obstacle (the paper's repulsion range),
    # within excuse_uav of another UAV, or the slot leaves the box.

    # m, a step is excused while the slot or the wingman is this close to an obstacle;
    # None: 4x [limits] separation (80 m at the paper's 20 m, its repulsion range)
    excuse_obstacle: float | None = field(default=None, metadata={"ge": 0.0})
    # m, ... or the wingman this close to another UAV; None: twice [limits] separation
    excuse_uav: float | None = field(default=None, metadata={"ge": 0.0})
    # s, a stall: this long without progress (the leader no closer to the target, no wingman
    # closer to its slot) while the leader is not at the target
    stall_time: float = field(default=60.0, metadata={"gt": 0.0})
    # m, the leader has arrived when its last planned position is this close to the target
    arrival_within: float = field(default=1.0, metadata={"gt": 0.0})

    # Default bounds with a default limit (None: the default stated beside each).

    # fraction, at most this share of the mission's samples excused; None: 0.5
    formation_excused_share: float | None = field(default=None, metadata={"ge": 0.0, "le": 1.0})
    # fraction, of the mission time: the largest formation_time allowed; None: 0.5
    formation_time_share: float | None = field(default=None, metadata={"gt": 0.0, "le": 1.0})

    # Optional bounds: scored only when given.

    # s, the largest time a wingman may take to form (instead of formation_time_share)
    formation_time: float | None = field(default=None, metadata={"gt": 0.0})
    # m, 95th percentile of the planned formation error (all wingmen's samples pooled)
    formation_error_p95: float | None = field(default=None, metadata={"gt": 0.0})
    # m, root mean square of the planned formation error (pooled)
    formation_error_rms: float | None = field(default=None, metadata={"gt": 0.0})
    # m, formation_error_p95 of the flight (flown wingman against the flown leader)
    flown_formation_error_p95: float | None = field(default=None, metadata={"gt": 0.0})
    # m, formation_error_rms of the flight
    flown_formation_error_rms: float | None = field(default=None, metadata={"gt": 0.0})
    # m, largest translation- and rotation-invariant shape error of the plan once every wingman
    # has formed (no exclusions)
    formation_shape_error_max: float | None = field(default=None, metadata={"gt": 0.0})
    # m, formation_shape_error_max of the flight
    flown_formation_shape_error_max: float | None = field(default=None, metadata={"gt": 0.0})
    # fraction, at least this share of the samples after the hold within formation_error_max's
    # limit (excused ones included)
    formation_time_in_bound: float | None = field(default=None, metadata={"ge": 0.0, "le": 1.0})

    # Flyability (scoring.flyability), scored only where given except tracking_error_stable_max,
    # which defaults to 1 m on scenarios with obstacles (the paper's "stable flight" claim).

    # m, 95th percentile of the tracking error |p - ref_p| over the logged samples
    tracking_error_p95: float | None = field(default=None, metadata={"gt": 0.0})
    # m, tracking error outside the first 10 s and 5 s after the reference accelerates > 2 m/s^2;
    # None: 1 m with terrain or zones, else not scored
    tracking_error_stable_max: float | None = field(default=None, metadata={"gt": 0.0})
    # fraction, the share of control ticks where some rotor's command lay outside its limits
    rotor_saturation_share: float | None = field(default=None, metadata={"ge": 0.0, "le": 1.0})
    tilt_max: float | None = field(default=None, metadata={"gt": 0.0})  # rad, largest tilt of a UAV
    # ratio, lower bound of the least (available - commanded total thrust) / weight
    thrust_margin_min: float | None = field(default=None)

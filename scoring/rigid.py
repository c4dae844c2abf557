"""The scorer's own judgement of a formation: rigid Eq. 8 slots, geometric exclusions, forming.

Nothing here reads what a planner says about itself: ``plan.target``, ``plan.influence`` and
``plan.formed_time`` are never used. Everything is rebuilt from the saved positions, the
leader's velocity, the scenario's ``[formation]``, ``[limits]``, ``[terrain]``, zones and box,
and the terrain grid (``terrain.npz``).

- **Frame** (Eqs. 5-7): x along the leader's velocity (its yaw psi and inclination theta, no
  roll), the central difference of its saved positions (``leader_velocity``: a planner's own
  ``v`` array is not read), while the leader moves at ``contract.slots.FRAME_SPEED`` or more; below that it holds its last direction,
  and before the leader first reaches that speed it is the direction from the leader's start to
  the target. Columns of R: x = (cos th cos psi, cos th sin psi, sin th), y = (-sin psi, cos psi, 0),
  z = (-sin th cos psi, -sin th sin psi, cos th).
- **Rigid slot** (Eq. 8): T*_i = p_L + R S_i, S_i from ``contract.slots.slot_offsets``.
- **Excused steps** (Remark 1), each with its reason: ``terrain`` (the slot or the wingman less than
  ``excuse_obstacle`` above the clearance floor: bilinear surface + clearance, measured
  vertically), ``zone`` (the slot or the wingman less than ``excuse_obstacle`` from a zone's
  surface, Euclidean, or inside it), ``uav`` (the slot or the wingman less than ``excuse_uav``
  from another UAV), ``box`` (the slot outside the planning box).
- **Forming**: a wingman has formed at the first time t_f from which it stays within
  ``formed_within`` of its slot for ``formed_hold`` seconds; its formation error is scored from
  t_f + formed_hold on, outside excused steps. ``formation_time`` is t_f - t_0.
- **A crash** (flown side) breaks the formation: from the first log sample at or after a
  wingman's crash time (``broken``), its distance is that of its logged wreck (``flight.p``,
  frozen where it came down) to its slot, never excused, and no forming run counts there; a
  crashed leader breaks every wingman's formation from its crash on, and the slots then follow
  its wreck. Other UAVs' exclusions (``uav``) see only live UAVs (``flown_positions``).
- **Shape error** (translation- and rotation-invariant): at each step, the RMS distance between
  the UAVs and the designed formation (leader at the origin, the slots) after centroid
  alignment and the optimal proper rotation (Kabsch, no scaling).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from contract import slots as geometry
from contract.errors import ScenarioError
from contract.slots import frame_rotations, rigid_slots, slot_offsets

from .limits import excuse_radii

TIME_EPS = 1e-9  # s, float slack when comparing sample times with the hold
REASONS = ("terrain", "zone", "uav", "box")


def frame_directions(v_lead: np.ndarray, start: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(N, 3) unit x axes of the slot frame, from the leader's velocity (N, 3), its start and
    the target (``contract.slots.frame_directions``)."""
    return geometry.frame_directions(v_lead, geometry.initial_direction(start, target))


def forming(t: np.ndarray, dist: np.ndarray, within: float, hold: float):
    """Per wingman: (formed time t_f or NaN (W,), first scored index (W,), N if never formed).

    dist (W, N) m to the slot; t_f is the start of the first run of samples within ``within``
    that lasts ``hold`` seconds; scoring starts at the first sample at or after t_f + hold.
    """
    t = np.asarray(t, float)
    n = len(t)
    formed = np.full(len(dist), np.nan)
    first = np.full(len(dist), n, dtype=int)
    for w, row in enumerate(np.asarray(dist)):
        ok = np.concatenate([[False], row <= within, [False]])
        edges = np.diff(ok.astype(np.int8))
        for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1, strict=True):
            if t[b] - t[a] >= hold - TIME_EPS:
                formed[w] = t[a]
                first[w] = int(np.searchsorted(t, t[a] + hold - TIME_EPS))
                break
    return formed, first


def shape_errors(p: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(N,) m, the RMS distance of the UAVs p (U, N, 3) from the designed formation (leader at
    the origin, then the slots (U-1, 3)) after centroid alignment and the best rotation; NaN at
    a step where a UAV has no position (after a crash)."""
    p = np.asarray(p, float)
    whole = np.all(np.isfinite(p), axis=(0, 2))
    out = np.full(p.shape[1], np.nan)
    if whole.any():
        out[whole] = _shape_errors(p[:, whole], offsets)
    return out


def _shape_errors(p: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    design = np.vstack([np.zeros(3), np.asarray(offsets, float)])
    design = design - design.mean(axis=0)
    pts = np.moveaxis(np.asarray(p, float), 1, 0)  # (N, U, 3)
    pts = pts - pts.mean(axis=1, keepdims=True)
    h = np.einsum("ui,nuj->nij", design, pts)  # covariance design^T pts, (N, 3, 3)
    u, _, vt = np.linalg.svd(h)
    sign = np.sign(np.linalg.det(np.einsum("nij,njk->nik", u, vt)))
    fix = np.ones((len(h), 3))
    fix[:, 2] = np.where(sign == 0, 1.0, sign)
    rot = np.einsum("nji,nj,nkj->nik", vt, fix, u)  # R = V diag(1,1,d) U^T
    moved = np.einsum("nij,uj->nui", rot, design)
    return np.sqrt(np.mean(np.sum((pts - moved) ** 2, axis=-1), axis=1))


@dataclass(frozen=True)
class Judgement:
    """The formation judged on one set of positions (planned, or flown)."""

    t: np.ndarray  # (N,) s
    slots: np.ndarray  # (W, N, 3) m, the rigid Eq. 8 slots
    distance: np.ndarray  # (W, N) m, |p_i - T*_i| (NaN where the wingman has no position)
    excused: dict[str, np.ndarray]  # reason -> (W, N) bool
    formed_time: np.ndarray  # (W,) s, t_f (NaN: never formed)
    first_scored: np.ndarray  # (W,) index of the first scored sample (N: never)
    broken: np.ndarray  # (W, N) bool, from a crash on (its own or the leader's): never excused

    @property
    def any_excused(self) -> np.ndarray:
        return np.any(np.stack(list(self.excused.values())), axis=0)

    @property
    def after_hold(self) -> np.ndarray:
        """(W, N) bool, samples at or after the end of the forming hold."""
        return np.arange(len(self.t))[None, :] >= self.first_scored[:, None]

    @property
    def scored(self) -> np.ndarray:
        """(W, N) bool, what the formation error is measured on."""
        return self.after_hold & ~self.any_excused & np.isfinite(self.distance)


def excuses(scenario, world, p: np.ndarray, slots: np.ndarray) -> dict[str, np.ndarray]:
    """reason -> (W, N) bool for wingmen p (U, N, 3) (row 0 the leader) and their slots."""
    radius, uav_radius = excuse_radii(scenario)
    wing = p[1:]
    floor = world.clearance

    def near_terrain(q: np.ndarray) -> np.ndarray:
        with np.errstate(invalid="ignore"):
            return world.height_above_surface(np.nan_to_num(q)) - floor < radius

    def near_zone(q: np.ndarray) -> np.ndarray:
        if not world.zones:
            return np.zeros(q.shape[:-1], bool)
        return np.min(world.zone_signed_distance(np.nan_to_num(q)), axis=0) < radius

    def near_uav(q: np.ndarray) -> np.ndarray:
        out = np.zeros(q.shape[:-1], bool)
        for w in range(len(q)):
            others = np.delete(p, w + 1, axis=0)  # (U-1, N, 3)
            d = np.linalg.norm(others - q[w][None], axis=-1)
            out[w] = np.nanmin(np.where(np.isnan(d), np.inf, d), axis=0) < uav_radius
        return out

    lo, hi = np.asarray(scenario.world.lo), np.asarray(scenario.world.hi)
    return {
        "terrain": near_terrain(slots) | near_terrain(wing),
        "zone": near_zone(slots) | near_zone(wing),
        "uav": near_uav(slots) | near_uav(wing),
        "box": np.any((slots < lo) | (slots > hi), axis=-1),
    }


def judge(scenario, world, t, p, slots, live=None, broken=None) -> Judgement:
    """The formation on positions p (U, N, 3) at times t against the slots (W, N, 3).

    live: the positions the exclusions look at (default p; the flight's: NaN after a crash);
    broken (W, N) bool: samples after a crash (module doc), never excused, never forming.
    """
    p = np.asarray(p, float)
    dist = np.linalg.norm(p[1:] - slots, axis=-1)
    broken = np.zeros(dist.shape, bool) if broken is None else np.asarray(broken, bool)
    b = scenario.bounds
    formed, first = forming(
        t, np.where(np.isnan(dist) | broken, np.inf, dist), b.formed_within, b.formed_hold
    )
    seen = p if live is None else np.asarray(live, float)
    excused = {r: m & ~broken for r, m in excuses(scenario, world, seen, slots).items()}
    return Judgement(np.asarray(t, float), slots, dist, excused, formed, first, broken)


def offsets_of(scenario) -> np.ndarray:
    return slot_offsets(scenario.formation, len(scenario.uav) - 1)


def leader_velocity(plan) -> np.ndarray:
    """(N, 3) m/s, the planned leader's velocity from its saved positions (central differences,
    one-sided at the ends), so the frame cannot be set by a velocity the plan merely claims."""
    return np.gradient(np.asarray(plan.p, float)[0], np.asarray(plan.t, float), axis=0)


def judge_plan(scenario, world, plan) -> Judgement:
    """The planned formation: slots from the planned leader's positions (and their velocity)."""
    p = np.asarray(plan.p, float)
    start, target = scenario.uav[0].start, scenario.target.position
    rot = frame_rotations(frame_directions(leader_velocity(plan), start, target))
    return judge(scenario, world, plan.t, p, rigid_slots(p[0], rot, offsets_of(scenario)))


def after_crash(flight) -> np.ndarray:
    """(U, M) bool, each UAV's log samples after its crash time (none: no crash): what the
    measures that stop at a crash leave out."""
    crash = np.asarray(flight.crash_time, float)
    t = np.asarray(flight.t, float)
    return t[None, :] > np.where(np.isnan(crash), np.inf, crash)[:, None]


def flown_positions(flight) -> np.ndarray:
    """(U, M, 3) flown positions, NaN after a UAV's crash (separation, clearance, zones)."""
    p = np.array(flight.p, float)
    p[after_crash(flight)] = np.nan
    return p


def crashed_from(flight) -> np.ndarray:
    """(U, M) bool, each UAV's log samples at or after its crash time (none: no crash)."""
    crash = np.asarray(flight.crash_time, float)
    t = np.asarray(flight.t, float)
    return t[None, :] >= np.where(np.isnan(crash), np.inf, crash)[:, None] - TIME_EPS


def judge_flight(scenario, world, plan, flight) -> Judgement:
    """The flown formation: slots from the flown leader's logged position and the rotation of
    the planned leader's velocity frame at the flight's log times (so the sensing jitter of the
    flown velocity does not swing slots far from the leader); a crash breaks it (module doc)."""
    ft = np.asarray(flight.t, float)
    v_plan = leader_velocity(plan)
    v = np.stack([np.interp(ft, np.asarray(plan.t, float), v_plan[:, a]) for a in range(3)], -1)
    start, target = scenario.uav[0].start, scenario.target.position
    rot = frame_rotations(frame_directions(v, start, target))
    p = np.asarray(flight.p, float)  # a crashed UAV's samples: its frozen wreck
    crashed = crashed_from(flight)
    broken = crashed[1:] | crashed[0][None]
    slots = rigid_slots(p[0], rot, offsets_of(scenario))
    return judge(scenario, world, ft, p, slots, live=flown_positions(flight), broken=broken)


def check_excuse_radii(scenario) -> None:
    """Refuse a formation whose designed neighbours sit within ``[bounds] excuse_uav`` of each
    other: every formed step would be excused, and the formation never scored."""
    if len(scenario.uav) < 2:
        return
    b = scenario.bounds
    radius = excuse_radii(scenario)[1]
    design = np.vstack([np.zeros(3), offsets_of(scenario)])
    gaps = np.linalg.norm(design[:, None] - design[None], axis=-1)
    closest = float(gaps[~np.eye(len(design), dtype=bool)].min())
    if closest <= radius:
        what = "twice [limits] separation" if b.excuse_uav is None else "its value"
        raise ScenarioError(
            f"the designed formation puts two UAVs {closest:g} m apart, within the UAV "
            f"exclusion radius {radius:g} m ({what}): every formed step would be excused; set "
            "[bounds] excuse_uav below that or widen the formation",
            key="[bounds] excuse_uav",
        )

"""``consensus_cbf``: distributed consensus formation control (Ren and Beard 2008, "Distributed
Consensus in Multi-vehicle Cooperative Control", chs. 4-5; Olfati-Saber and Murray 2004) behind
the control-barrier-function safety filter of Wang, Ames and Egerstedt 2017 (``cbf``).

Every UAV is a double integrator p'' = u, exact over ``[planner] dt`` (u held over the step). A
virtual leader r flies the leader's timed global path (``global_path.reference``), waiting for
the wingmen (formation feedback, ``Pace``). UAV i's desired point is xi_i = r + R d_i, d_i its
slot (``contract.slots``, d_0 = 0), R the frame of Eqs. 5-7 on r's velocity. With
e_i = p_i - xi_i the nominal is second-order consensus with a virtual leader (Ren and Beard ch. 5):

    u_i = xi_i'' - (1/W) {sum_j a_ij [k_p (e_i - e_j) + k_v (e_i' - e_j')] + g_i [k_p e_i + k_v e_i']}

W = U - 1, so e'' = -M (k_p e + k_v e'), M = (L + G) / W. The graph: the leader alone is pinned
(g_0 = W) and hears only the virtual leader, which so reaches every agent (Ren and Beard's
condition for consensus tracking); each wingman hears the leader (a_i0 = W) and every other
wingman (a_ij = 1): the wingmen take their slots from the leader actually flying (those the
scorer judges), and a wingman held off its slot by a barrier moves each other one by 1/U of its
error (1/2 with equal weights). M's eigenvalues are 1 (the leader's error, the wingmen's common
offset) and 2 (their disagreements), whatever U. k_p = omega^2, k_v = 2 omega: critically damped
at 1, overdamped at 2 (slow pole 0.59 omega); omega = 0.4 rad/s, a tenth of the flight's position
loop (4 rad/s, docs/gains.md). The nominal's feedback changes by at most ``[planner] jerk_max``
per axis and its speed nears the limits at ``[planner] speed_tau`` (the built-in planner's jerk
bound and governor). The filter (``cbf``) then gives each UAV u = argmin |u - u_nom|^2 under the
limits and its barriers; where that has no solution, the UAV brakes as hard as the limits allow
(counted, ``provenance["qp_fallbacks"]``).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from contract.planning import Remedies
from contract.plugins import package_version
from contract.slots import FRAME_SPEED, frame_directions, frame_rotations, rigid_slots, slot_offsets
from planner.api import Plan, PlanningError, formed_times
from planner.mission import descent_limit

from . import cbf
from .virtual_structure import clamp_into_box
from .vs_timing import TimingParams

TRACKING_ALLOWANCE = 2.0  # m, each UAV's flown deviation from its plan the margins leave room
# for where [bounds] tracking_error_max is not given (the paper's claim, Fig. 14)
ACTIVE = 1e-6  # m/s^2: a barrier row this close to binding counts as acting (Plan.influence)
PROGRESS_CALLS = 200  # progress is reported about this many times
WALL_RATE = 1.0  # m/s: a wall's barrier h may fall at the full braking when it is this small
PULL_TIME = 20.0  # s, a reference ending past a wall is pulled in over this (pulled_in)


class Reference(NamedTuple):  # the virtual leader: t (N,) s uniform at dt from 0, p, v, a (N, 3)
    t: np.ndarray
    p: np.ndarray
    v: np.ndarray
    a: np.ndarray


@dataclass(frozen=True)
class ConsensusParams:
    """The tuning of the consensus and of the filter (module doc: why these values)."""

    omega: float = 0.4  # rad/s, bandwidth of the critically damped common mode
    brake_share: float = 0.5  # -, of env.inner the barriers brake at (the rest: headroom)
    # s/m^2, the barriers' gamma of dh/dt >= -gamma h^3; None: a_brake / v_horizontal^3, so h
    # may fall at the braking acceleration when it equals the top speed and ever slower below
    gamma: float | None = None
    sidestep_share: float = 1.0  # -, of a pair's push the deadlock breaker turns (cbf.sidestep)
    jerk_max: float | None = None  # m/s^3 per axis, the nominal's rate; None: [planner] jerk_max
    pace_share: float = 0.1  # -, of a_horizontal the changes of pace may add (Pace)
    feedback: bool = True  # the virtual leader waits for the wingmen (Pace); False: it does not
    filtered: bool = True  # False: the nominal consensus alone, no safety filter (tests)


def plan(scenario, world, *, progress=None) -> Plan:
    """Plan the scenario's mission on ``world``: the virtual leader on the leader's global path
    (``planner.baselines.global_path``), the consensus behind the safety filter."""
    from .global_path import reference

    return plan_on(scenario, world, Reference(*reference(scenario, world)), progress=progress)


class Motion(NamedTuple):  # what the UAVs are steered along: N samples at dt from 0
    xi: np.ndarray  # (U, N, 3) m, each UAV's desired point
    xi_v: np.ndarray  # (U, N, 3) m/s, its velocity
    xi_a: np.ndarray  # (U, N, 3) m/s^2, its acceleration (the feed-forward)
    rot: np.ndarray  # (N, 3, 3) the slot frame
    guide: np.ndarray  # (N, 3) m, the virtual leader


def pulled_in(ref: Reference, lo, hi) -> Reference:
    """The reference with its end inside [lo, hi] (m): where it ends past a wall (a target on
    the box's boundary), its last PULL_TIME s move back along its final heading by the least
    that brings the end inside, as a smoothstep in time. A leader braked by the wall instead
    (or a path bent into the box) would turn as it slows, and the frame the scorer holds below
    FRAME_SPEED with it: degrees, tens of metres at the outer slots."""
    end, moving = ref.p[-1], np.flatnonzero(np.linalg.norm(ref.v, axis=1) > 1e-9)
    heading = ref.v[moving[-1]] / np.linalg.norm(ref.v[moving[-1]]) if moving.size else end * 0
    above, below = end - np.asarray(hi), np.asarray(lo) - end
    out, outward = np.maximum(np.maximum(above, below), 0.0), np.where(above > 0, heading, -heading)
    if not np.any(out) or np.any((out > 0) & (outward < 1e-3)):
        return ref
    back = float(np.max(out / np.maximum(outward, 1e-3)))
    x = np.clip((ref.t - ref.t[-1] + PULL_TIME) / PULL_TIME, 0.0, 1.0)[:, None]
    w, dw = x * x * (3 - 2 * x), 6 * x * (1 - x) / PULL_TIME
    return Reference(ref.t, ref.p - back * w * heading, ref.v - back * dw * heading, ref.a)


def slot_motion(scenario, ref: Reference, lo, hi) -> Motion:
    """The desired motion of every UAV: xi_i = r + R d_i, r ``pulled_in`` [lo, hi], the frame R
    along r' as the scorer's (its first direction before it moves), a wingman's slot held in
    [lo, hi] by the virtual structure's smooth clamp (a slot past a wall is not flown, a wingman
    held there would drag the others); xi' is r' plus the central differences of xi_i - r, and
    xi'' the forward differences of xi' (so that u = xi'' held over a step carries xi' exactly)."""
    ref = pulled_in(ref, lo, hi)
    offsets = slot_offsets(scenario.formation, len(scenario.uav) - 1)
    speed = np.linalg.norm(ref.v, axis=1)
    moving = np.flatnonzero(speed >= FRAME_SPEED)
    initial = np.asarray(scenario.target.position, float) - scenario.starts[0]
    initial = ref.v[moving[0]] / speed[moving[0]] if moving.size else initial
    rot = frame_rotations(frame_directions(ref.v, initial / max(np.linalg.norm(initial), 1e-12)))
    slots = clamp_into_box(rigid_slots(ref.p, rot, offsets), lo, hi, TimingParams().band)
    arm = np.concatenate([np.zeros((1, *ref.p.shape)), slots - ref.p[None]])
    dt = float(ref.t[1] - ref.t[0])
    xi_v = ref.v[None] + np.gradient(arm, dt, axis=1)
    xi_a = np.concatenate([np.diff(xi_v, axis=1) / dt, np.zeros_like(xi_v[:, :1])], axis=1)
    return Motion(ref.p[None] + arm, xi_v, xi_a, rot, ref.p)


def consensus_matrix(n_uav: int) -> np.ndarray:
    """M = (L + G) / W (U, U), W = U - 1: the leader pinned (g_0 = W) and deaf to the wingmen,
    each wingman hearing the leader (a_i0 = W) and every other wingman (a_ij = 1)."""
    w = max(n_uav - 1, 1)
    a = np.ones((n_uav, n_uav)) - np.eye(n_uav)
    a[1:, 0], a[0] = w, 0.0
    m = np.diag(a.sum(axis=1)) - a
    m[0, 0] = w
    return m / w


@dataclass(frozen=True)
class Setup:
    """What every step of the loop reads: the gains, the margins, the limits' polytopes."""

    dt: float  # s
    k_p: float  # 1/s^2
    k_v: float  # 1/s
    jerk: float  # m/s^2 per step per axis (jerk_max dt)
    m: np.ndarray  # (U, U) (L + G) / W, consensus_matrix
    env: cbf.Envelope
    a_brake: float  # m/s^2, the barriers' braking
    side: float  # -, the deadlock breaker's share (cbf.sidestep)
    tau: float  # s, the speed governor's time constant
    gamma: float  # s/m^2
    gamma_wall: float  # s/m^2, env.inner / WALL_RATE^3: the box is no obstacle (safety_filter)
    wait_lag: float  # m, [planner] wait_lag (scaled): the virtual leader halts at this lag
    pace: float  # 1/s, the largest rate of change of the virtual leader's pace
    separation: float  # m, [limits] separation: a pair's barrier holds once it is this far apart
    d_pair: float  # m, the pairs' filter distance: separation + 2 (allowance + slip)
    floor: float  # m above the surface: clearance + allowance + slip
    zone_margin: float  # m: allowance + slip
    slip: float  # m, the sampled-data slip a dt^2 (the desired points keep it from [lo, hi])
    lo: np.ndarray  # (3,) m, the box shrunk by the slip
    hi: np.ndarray  # (3,) m
    filtered: bool  # False: the nominal alone

    @classmethod
    def of(cls, scenario, params: ConsensusParams) -> Setup:
        lim, prm, dt = scenario.limits, scenario.planner, scenario.planner.dt
        capped = dataclasses.replace(Remedies.none(), descent_cap=True)  # a quadrotor falls at g
        env = cbf.Envelope.of(lim, descent_limit(lim, prm, capped))
        a_brake = params.brake_share * env.inner
        track = scenario.bounds.tracking_error_max
        allowance = TRACKING_ALLOWANCE if track is None else track
        # sampled-data slip: u is held over a step, the barrier sees the state once a step
        slip = max(lim.a_horizontal, lim.a_vertical) * dt**2
        gamma = a_brake / lim.v_horizontal**3 if params.gamma is None else params.gamma
        pace = params.pace_share * lim.a_horizontal / max(lim.v_horizontal, lim.v_vertical)
        jerk = prm.jerk_max if params.jerk_max is None else params.jerk_max
        return cls(dt=dt, k_p=params.omega**2, k_v=2.0 * params.omega, jerk=jerk * dt,
                   m=consensus_matrix(len(scenario.uav)), env=env, a_brake=a_brake,
                   side=params.sidestep_share, tau=prm.speed_tau, gamma=gamma,
                   gamma_wall=env.inner / WALL_RATE**3, wait_lag=prm.at_scale(lim).wait_lag,
                   pace=pace, separation=lim.separation,
                   d_pair=lim.separation + 2.0 * (allowance + slip),
                   floor=scenario.terrain.clearance + allowance + slip,
                   zone_margin=allowance + slip, slip=slip, lo=np.asarray(scenario.world.lo) + slip,
                   hi=np.asarray(scenario.world.hi) - slip, filtered=params.filtered)  # fmt: skip


def nominal(s: Setup, p, v, xi, xi_v, xi_a, last, held) -> tuple[np.ndarray, np.ndarray]:
    """(U, 3) m/s^2: the consensus law (module doc) and, with the filter, its deadlock breaker
    (``cbf.sidestep``), within the acceleration limits, its speed nearing the limits at s.tau
    (``cbf.Envelope.govern``); and its feedback, the part beyond the feed-forward xi_a, whose
    change from the ``last`` one (not from the filtered command: a UAV held by a barrier keeps
    asking) is held within s.jerk per axis (the feed-forward, planned smooth, is left whole).
    The wingmen ``held`` (U,) by a barrier at the last step drop out of the others' sums
    (switching topology, Ren and Beard ch. 2: every wingman still hears the leader)."""
    e, e_v = p - xi, v - xi_v
    drop = ~np.eye(len(p), dtype=bool) & held[None, :]
    m = np.where(drop, 0.0, s.m) + np.diag(np.where(drop, s.m, 0.0).sum(axis=1))
    raw = xi_a - m @ (s.k_p * e + s.k_v * e_v)
    if s.filtered and len(p) > 1:
        raw = raw + cbf.sidestep(p, raw, s.d_pair, s.side)
    feedback = last + np.clip(s.env.clip(raw) - xi_a - last, -s.jerk, s.jerk)
    return s.env.govern(s.env.clip(xi_a + feedback), v, s.tau, xi_a), feedback


def barrier_rows(s: Setup, world, p: np.ndarray, v: np.ndarray, engaged) -> cbf.Rows:
    """Every UAV's barrier rows: the box, the terrain, the zones, its halves of the pairs (those
    ``engaged`` (U, U): once as far apart as the separation, the scorer's rule)."""
    parts = [cbf.box_rows(s.lo, s.hi, p, v, s.env.inner, s.gamma_wall),
             cbf.terrain_rows(world, p, v, s.floor, s.dt, s.a_brake, s.gamma),
             cbf.zone_rows(world, p, v, s.zone_margin, s.a_brake, s.gamma)]  # fmt: skip
    if len(p) > 1:
        parts.append(cbf.pair_rows(p, v, s.d_pair, s.a_brake, s.gamma, engaged))
    return cbf.Rows(*(np.concatenate([getattr(r, k) for r in parts], 1) for k in "cb"))


def safety_filter(s: Setup, qps, world, p, v, u_nom, engaged):
    """Each UAV's own program (decentralised: it reads the others' states, not their choices):
    u (U, 3) m/s^2, acting (U,) (a barrier row binding, or the fallback), fallback (U,) (no
    solution: the hardest braking). The box is no obstacle: its walls only keep the plan inside,
    late and with all the braking there is (gamma_wall, env.inner)."""
    n_uav = len(p)
    if not s.filtered:
        return u_nom, np.zeros(n_uav, bool), np.zeros(n_uav, bool)
    rows = barrier_rows(s, world, p, v, engaged)
    u, acting, fallback = np.zeros_like(u_nom), np.zeros(n_uav, bool), np.zeros(n_uav, bool)
    for i in range(n_uav):
        c_lim, b_lim = s.env.rows(v[i], s.dt)
        c, b = np.vstack([c_lim, rows.c[i]]), np.r_[b_lim, rows.b[i]]
        ui = qps[i].solve(u_nom[i], c, b)
        fallback[i] = ui is None
        u[i] = s.env.brake(v[i], s.dt) if ui is None else ui
        acting[i] = fallback[i] or bool(np.any(rows.b[i] - rows.c[i] @ u[i] < ACTIVE))
    return u, acting, fallback


def _check_reference(ref: Reference, dt: float) -> Reference:
    t, p, v, a = (np.asarray(x, float) for x in ref)
    n = len(t)
    shaped = n >= 2 and t.shape == (n,) and all(x.shape == (n, 3) for x in (p, v, a))
    if not shaped or not all(np.all(np.isfinite(x)) for x in (t, p, v, a)):
        raise PlanningError("consensus_cbf: the reference must be finite t (N,), p, v, a (N, 3)")
    if np.max(np.abs(np.diff(t) - dt)) > 1e-6 * dt:
        raise PlanningError(f"consensus_cbf: the reference is not sampled at dt = {dt:g} s")
    return Reference(t, p, v, a)


def plan_on(scenario, world, ref: Reference, params: ConsensusParams = ConsensusParams(), *,
            progress=None) -> Plan:  # fmt: skip
    """The plan of the consensus behind the filter with the virtual leader on ``ref`` (the
    reference of ``global_path``, or any timed trajectory from the leader's start)."""
    s = Setup.of(scenario, params)
    ref = _check_reference(ref, s.dt)
    motion = slot_motion(scenario, ref, s.lo + s.slip, s.hi - s.slip)
    run = simulate(scenario, world, s, motion, progress, params.feedback)
    return to_plan(scenario, run)


class Run(NamedTuple):  # the simulated team: K samples at dt from 0
    p: np.ndarray  # (U, K, 3) m
    v: np.ndarray  # (U, K, 3) m/s
    a: np.ndarray  # (U, K, 3) m/s^2, applied from sample k to k + 1 (the last: the one before)
    guide: np.ndarray  # (K, 3) m, the virtual leader (held at its end)
    rot: np.ndarray  # (K, 3, 3) the slot frame
    acting: np.ndarray  # (U, K) bool, a barrier acted (or the fallback braked)
    fallbacks: int  # UAV steps braked because the program had no solution
    solves: int  # programs solved
    seconds: float  # s of wall time in the filter


def _settled(scenario, p, v, goal, arrive_tol: float) -> bool:
    slow = np.max(np.linalg.norm(v, axis=-1)) < scenario.planner.settle_speed
    return bool(slow and np.linalg.norm(p[0] - goal) <= arrive_tol)


class Pace:
    """The virtual leader's progress along its reference, with formation feedback (Ren and Beard
    2004): its reference time runs at sigma in [0, 1] seconds per second, sigma steered toward
    1 - lag / ``[planner] wait_lag`` (lag: the farthest wingman's distance from its slot on the
    leader), a halt at wait_lag, changing by at most s.pace per second (the leader's extra
    acceleration r' sigma' within ``pace_share`` of a_horizontal). Without feedback, sigma = 1."""

    def __init__(self, s: Setup, motion: Motion, feedback: bool):
        self.s, self.m, self.feedback = s, motion, feedback
        self.n, self.j, self.sigma = motion.xi.shape[1], 0.0, None  # j: samples passed

    def at(self, arr: np.ndarray) -> np.ndarray:
        """arr (U, N, 3) at the reference time reached, linearly between its samples."""
        j0 = min(int(self.j), self.n - 1)
        w = self.j - j0
        return arr[:, j0] if w == 0.0 else (1.0 - w) * arr[:, j0] + w * arr[:, j0 + 1]

    def desired(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """xi, xi', xi'' (U, 3) now, the pace updated from the positions p (U, 3)."""
        xi = self.at(self.m.xi)
        if self.done:
            return xi, np.zeros_like(xi), np.zeros_like(xi)
        lag = np.linalg.norm((p[1:] - p[0]) - (xi[1:] - xi[0]), axis=-1).max(initial=0.0)
        goal = float(np.clip(1.0 - lag / self.s.wait_lag, 0.0, 1.0)) if self.feedback else 1.0
        old = goal if self.sigma is None else self.sigma
        self.sigma = old + float(
            np.clip(goal - old, -self.s.pace * self.s.dt, self.s.pace * self.s.dt)
        )
        rate = (self.sigma - old) / self.s.dt
        xi_v = self.at(self.m.xi_v)
        return xi, xi_v * self.sigma, self.at(self.m.xi_a) * self.sigma**2 + xi_v * rate

    def advance(self) -> None:
        self.j = min(self.j + self.sigma, self.n - 1.0)

    @property
    def done(self) -> bool:
        return self.j >= self.n - 1

    @property
    def index(self) -> int:
        return min(round(self.j), self.n - 1)


def simulate(scenario, world, s: Setup, motion: Motion, progress=None, feedback=True) -> Run:
    """Fly the team from its starts (at rest) until the virtual leader has arrived and every UAV
    has settled (slower than ``[planner] settle_speed``, the leader within ``arrive_tol``), or
    ``[planner] t_max``; ``feedback``: the virtual leader waits for the wingmen (``Pace``)."""
    n_ref, n_uav, dt = motion.xi.shape[1], len(scenario.uav), s.dt
    k_max = max(2, math.floor(scenario.planner.t_max / dt + 1e-9) + 1)
    out, index = np.zeros((3, n_uav, k_max, 3)), np.zeros(k_max, int)
    acting = np.zeros((n_uav, k_max), bool)
    p, v, u = scenario.starts.copy(), np.zeros((n_uav, 3)), np.zeros((n_uav, 3))
    fb, engaged = u.copy(), np.zeros((n_uav, n_uav), bool)
    n_rows = 2 * (cbf.SIDES + 2) + 7 + len(world.zones) + n_uav - 1
    a_max = max(scenario.limits.a_horizontal, scenario.limits.a_vertical)
    qps = [cbf.SafetyQP(n_rows, a_max) for _ in range(n_uav)] if s.filtered else []
    goal = np.asarray(scenario.target.position, float)
    arrive_tol = scenario.planner.at_scale(scenario.limits).arrive_tol
    fallbacks, spent, every, pace = (
        0,
        0.0,
        max(1, n_ref // PROGRESS_CALLS),
        Pace(s, motion, feedback),
    )
    for k in range(k_max):
        out[0, :, k], out[1, :, k], index[k] = p, v, pace.index
        if k == k_max - 1 or (pace.done and _settled(scenario, p, v, goal, arrive_tol)):
            out[2, :, k] = u  # the acceleration that reached this last sample
            break
        held = acting[:, k - 1] & (np.arange(n_uav) > 0)  # (column -1 is all False at k = 0)
        u_nom, fb = nominal(s, p, v, *pace.desired(p), fb, held)
        pace.advance()
        start = time.perf_counter()
        engaged |= np.linalg.norm(p[:, None] - p[None], axis=-1) >= s.separation
        u, acting[:, k], fallback = safety_filter(s, qps, world, p, v, u_nom, engaged)
        spent += time.perf_counter() - start
        out[2, :, k], fallbacks = u, fallbacks + int(fallback.sum())
        p, v = p + v * dt + 0.5 * dt * dt * u, v + u * dt
        if not np.all(np.isfinite(p)):
            raise PlanningError(f"consensus_cbf: a UAV went non-finite at t = {(k + 1) * dt:.1f} s")
        if progress is not None and k % every == 0:
            progress(min(0.99, pace.j / n_ref))
    if progress is not None:
        progress(1.0)
    n, idx = k + 1, index[: k + 1]
    solves = n * n_uav if s.filtered else 0
    return Run(out[0, :, :n], out[1, :, :n], out[2, :, :n], motion.guide[idx], motion.rot[idx],
               acting[:, :n], fallbacks, solves, spent)  # fmt: skip


def to_plan(scenario, run: Run) -> Plan:
    """The ``Plan`` of a run: target T for the leader, for wingman i its slot on the leader
    actually flying (p_0 + R d_i, what the consensus steers it to), the virtual leader as the
    guide; formed times against those slots."""
    names, dt = scenario.names, scenario.planner.dt
    n = run.p.shape[1]
    t = dt * np.arange(n)
    lo, hi = np.array(scenario.world.lo), np.array(scenario.world.hi)
    outside = np.any((run.p < lo - 1e-9) | (run.p > hi + 1e-9), axis=-1)
    if outside.any():
        i, k = np.argwhere(outside)[0]
        raise PlanningError(f"consensus_cbf: {names[i]} left the world box at t = {t[k]:.1f} s")
    offsets = slot_offsets(scenario.formation, len(names) - 1)
    goal = np.asarray(scenario.target.position, float)
    target = np.empty_like(run.p)
    target[0] = goal
    target[1:] = rigid_slots(run.p[0], run.rot, offsets)
    prm = scenario.planner.at_scale(scenario.limits)
    provenance = {"planner": "consensus_cbf", "target": "planner.baselines.consensus_cbf:plan",
                  "version": package_version("planner"), "method": None, "remedies": None,
                  "qp_solves": run.solves, "qp_fallbacks": run.fallbacks,
                  "filter_seconds": round(run.seconds, 3)}  # fmt: skip
    return Plan(t=t, names=tuple(names), p=run.p, v=run.v, a=run.a, target=target,
                influence=run.acting, guide=run.guide, provenance=provenance,
                formed_time=formed_times(t, run.p, target, prm.settle_tol, prm.settle_hold),
                reached=bool(np.linalg.norm(run.p[0, -1] - goal) <= prm.arrive_tol))  # fmt: skip

"""Feasibility of a generated mission, checked on the scenario as the loader builds it.

``feasibility(mission)`` loads the mission through ``harness.setup.load_setup`` (every check
of the loader first) and then checks, on the world it built, with the formation's extents
(``formation.extent_of``: cross radius r, reach, least distance) and the separation s:

- ``box_room``: the leader's start and the target at least r inside the box's walls, and the
  formation's height (its slots' largest |z|) plus ``[planner] box_margin`` under its top;
- ``starts_clear``: the leader's start's gap (height above terrain + clearance, distance to
  every zone: ``planner.guide.constraint_gap``) at least r + s, every wingman's at least s;
- ``starts_apart``: no two starts closer than s;
- ``target_clear``: the target's gap at least r + s, and the repulsion band (``[planner]
  d_safe`` scaled) where the planner is not ``goal_aware`` (the loader's own rule);
- ``corridor``: a tube of radius r from the leader's start to the target, inside the box less
  r at its walls and the formation's height at its top and bottom (``corridor.corridor``);
- ``arrival``: the slots about the target, the frame along the corridor's last leg, inside the
  box and with a gap of at least s;
- ``bound``: ``[bounds] formation_error_max`` is min(8 m, 4 % of the spacing; of custom slots,
  of their least distance), the issue's pass criterion;
- the kind's own checks (``kind_checks``).

Each check is a ``Check`` (name, ok, value, the requirement in words); ``Feasibility.evidence``
is what the tag records.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from contract.errors import ScenarioError
from planner.guide import constraint_gap

from .corridor import corridor, shrunk_box
from .formation import extent_of, placed
from .kind_checks import KIND_CHECKS, Check, Context, check

__all__ = ["Check", "Feasibility", "feasibility"]

EVIDENCE_DIGITS = 3  # decimals of the numbers the tag records (mm: no machine's rounding shows)


@dataclass(frozen=True)
class Feasibility:
    """Every check of one mission."""

    checks: tuple[Check, ...]
    corridor_length: float = math.nan  # m, the corridor's length (nan: none found)

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.checks)

    @property
    def failures(self) -> tuple[Check, ...]:
        return tuple(c for c in self.checks if not c.ok)

    def first_failure(self) -> str:
        """One line: the first failed check (empty when none failed)."""
        bad = self.failures
        return "" if not bad else f"{bad[0].name}: {bad[0].value} (needs {bad[0].requirement})"

    def evidence(self) -> dict:
        out = {}
        for c in self.checks:
            value = round(c.value, EVIDENCE_DIGITS) if isinstance(c.value, float) else c.value
            out[c.name] = {"ok": c.ok, "value": value, "requirement": c.requirement}
        return out


def feasibility(mission, *, airframe: bool = False) -> Feasibility:
    """The checks of the module's text on ``mission`` (a ``mission.Mission``); ``airframe``:
    the loader checks the quadrotor and the controller too (MuJoCo)."""
    from harness.setup import load_setup

    with mission.folder() as base_dir:
        try:
            setup = load_setup(mission.scenario, airframe=airframe, base_dir=str(base_dir),
                               name=mission.name)  # fmt: skip
        except ScenarioError as err:
            return Feasibility((Check("loads", False, " ".join(str(err).split()), "the loader"),))
    ctx = _context(setup, mission)
    checks = [Check("loads", True, "yes", "the loader's checks")]
    checks += _general(ctx)
    checks += KIND_CHECKS[mission.kind](ctx)
    return Feasibility(tuple(checks), ctx.corridor.length)


def _context(setup, mission) -> Context:
    from contract.planning import scale_of

    s = setup.scenario
    extent = extent_of(mission.scenario.get("formation", {}), len(s.uav) - 1)
    height = float(np.max(np.abs(extent.slots[:, 2]), initial=0.0)) + s.planner.box_margin
    box = shrunk_box(s.world, extent.cross_radius, height)
    found = corridor(setup.world, box, s.uav[0].start, s.target.position, extent.cross_radius)
    band = s.planner.d_safe * scale_of(s.planner, s.limits)
    return Context(s, setup.world, extent, band, box, found, mission.tag.get("params", {}))


def _gap(ctx: Context, points) -> np.ndarray:
    with np.errstate(all="ignore"):
        return constraint_gap(ctx.world, np.atleast_2d(points), ctx.world.clearance)


def _general(ctx: Context) -> list[Check]:
    s, r, sep = ctx.scenario, ctx.extent.cross_radius, ctx.scenario.limits.separation
    starts, target = s.starts, np.asarray(s.target.position, float)
    out = [_box_room(ctx, starts[0], target)]
    gaps = _gap(ctx, starts)
    slack = min(gaps[0] - (r + sep), *(gaps[1:] - sep)) if len(gaps) > 1 else gaps[0] - (r + sep)
    out.append(check("starts_clear", bool(slack >= 0.0), float(slack),
                     "leader's gap - (r + s) >= 0 and each wingman's gap - s >= 0"))  # fmt: skip
    pair = np.linalg.norm(starts[:, None] - starts[None], axis=-1)[np.triu_indices(len(starts), 1)]
    least = float(pair.min()) if pair.size else math.inf
    out.append(check("starts_apart", bool(least >= sep), least, f">= s = {sep:g} m"))
    # inside the band only where the planner's goal_aware remedy reaches it (the loader's rule)
    need = r + sep if s.planner.active.goal_aware else max(ctx.band, r + sep)
    gap = float(_gap(ctx, target)[0])
    out.append(check("target_clear", bool(gap >= need), gap, f">= {need:.4g} m (r + s; band)"))
    c = ctx.corridor
    value = f"radius {r:.4g} m, length {c.length:.6g} m, least gap {c.least_gap:.4g} m, cell {c.cell:.3g} m"
    out.append(
        check(
            "corridor", c.found, value if c.found else c.reason, f"a tube of radius r = {r:.4g} m"
        )
    )
    out.append(_arrival(ctx, target))
    written = s.bounds.formation_error_max
    want = round(ctx.extent.bound, 3)
    out.append(
        check("bound", written == want, written, f"min(8 m, 4 % of the spacing) = {want:g} m")
    )
    return out


def _box_room(ctx: Context, leader, target) -> Check:
    s, r = ctx.scenario, ctx.extent.cross_radius
    lo, hi = np.array(s.world.lo), np.array(s.world.hi)
    height = float(np.max(np.abs(ctx.extent.slots[:, 2]), initial=0.0)) + s.planner.box_margin
    room = [
        min(p[0] - lo[0], hi[0] - p[0], p[1] - lo[1], hi[1] - p[1]) - r for p in (leader, target)
    ] + [min(p[2] - lo[2], hi[2] - p[2]) - height for p in (leader, target)]
    least = float(min(room))
    return check("box_room", least >= 0.0, least,
                 "the ends r inside the walls and the formation's height inside top and bottom")  # fmt: skip


def _arrival(ctx: Context, target) -> Check:
    s, sep = ctx.scenario, ctx.scenario.limits.separation
    slots = placed(target, ctx.corridor.arrival_heading, ctx.extent.slots)
    lo, hi = np.array(s.world.lo), np.array(s.world.hi)
    inside = bool(np.all(slots >= lo) and np.all(slots <= hi))
    gap = float(_gap(ctx, slots).min()) if len(slots) else math.inf
    ok = inside and gap >= sep and ctx.corridor.found
    value = f"least gap {gap:.4g} m, {'inside' if inside else 'outside'} the box"
    return check("arrival", ok, value, f"the slots about the target inside, gap >= s = {sep:g} m")

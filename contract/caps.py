"""Ceilings on the work a scenario may ask for: the ``[caps]`` table and the cost estimate.

A finite but absurd scenario (20,000 UAVs, a 1e7 m world at fine resolution, ``dt = 1e-9``) must
be refused before any work starts, with the estimate in the message, not end in a
``MemoryError`` after minutes. ``estimate(scenario)`` is an upper bound of the work of each
stage, from the keys alone (the mission lasts at most ``[planner] t_max``); ``check_costs``
compares it with the scenario's ``[caps]`` and raises ``ScenarioError`` naming the key that
drives the estimate and the ``[caps]`` key that raises the ceiling on purpose.

The per-item byte counts are the arrays each stage keeps per item (documented below), rounded
up; the estimate is meant to be the right order of magnitude, not exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from .errors import ScenarioError
from .ranges import WORK, Range

__all__ = ["Caps", "Estimate", "check_costs", "check_frames", "estimate"]

GIB = 1024**3

# The ranges of the ceilings: a ceiling beyond any machine's or any swarm's is no ceiling.
MEMORY = Range("GiB", "1e5 GiB (98 TiB): more than one machine holds", gt=0.0, le=1.0e5)
UAVS = Range("count", "a million UAVs: more than any swarm flown", ge=1, le=10**6)
CELLS = Range("count", "1e13 nodes are 1.6 PB at 160 B each", ge=4, le=10**13)
FRAMES = Range("count", "1e9 frames are 190 days of video at 60 fps", ge=1, le=10**9)
PIXELS = Range("count", "1e9 pixels are seven 16K frames", ge=256, le=10**9)
RUNS = Range("count", "1e9 runs: a ceiling above is none", ge=1, le=10**9)


@dataclass(frozen=True)
class Caps:
    """``[caps]``: documented ceilings; raise one on purpose to run a bigger job."""

    memory_gb: float = field(default=4.0, metadata={"range": MEMORY})  # the estimated peak memory
    uavs: int = field(default=64, metadata={"range": UAVS})  # UAVs in one scenario
    # nodes of the height grid over the box (span / resolution + 1, squared), and the
    # samples a DEM file's header may declare (read before the file is loaded)
    terrain_cells: int = field(default=16_000_000, metadata={"range": CELLS})
    # peaks x grid nodes (the cost of summing the Gaussian peaks)
    terrain_work: float = field(default=2.0e9, metadata={"range": WORK})
    # planner steps x UAVs: (t_max / dt + 1) x U
    plan_steps: float = field(default=5.0e7, metadata={"range": WORK})
    # steps of the Riccati recursion: horizon / dt
    riccati_steps: float = field(default=1.0e6, metadata={"range": WORK})
    # cells of the guide path's 3-D grid (grid_xy, grid_z)
    guide_cells: float = field(default=2.0e7, metadata={"range": WORK})
    # physics steps x UAVs: t_max / physics_dt x U
    flight_steps: float = field(default=2.0e9, metadata={"range": WORK})
    frames: int = field(default=100_000, metadata={"range": FRAMES})  # frames of a video (s x fps)
    # pixels of one video frame (width x height)
    frame_pixels: int = field(default=3840 * 2160, metadata={"range": PIXELS})
    runs: int = field(default=100_000, metadata={"range": RUNS})  # runs of one campaign


# Bytes each stage keeps per item (upper bounds, rounded up):
# a grid node: z, the 4 bilinear coefficients twice (patches and their flat copies), the nearest-
# point table's share, the MuJoCo heightfield and the renderer's copy: about 20 doubles.
BYTES_PER_CELL = 160
# a planner step of one UAV: p, v, a, target, guide (3 doubles each), influence, the steps'
# intermediate arrays: about 32 doubles.
BYTES_PER_PLAN_STEP = 256
# a guide-grid cell: occupancy, index, distance, predecessor, 13 edges of 2 ints and a double.
BYTES_PER_GUIDE_CELL = 400
# a logged flight sample of one UAV: p, v, rpy, ref_p, ref_v (3 each), rotor speeds (4), the
# controller's logs: about 32 doubles.
BYTES_PER_LOG_SAMPLE = 256


@dataclass(frozen=True)
class Estimate:
    """The work a scenario asks for, at most (the mission lasting ``t_max``)."""

    uavs: int
    terrain_cells: float  # grid nodes
    terrain_work: float  # peaks x grid nodes
    plan_steps: float  # planner steps x UAVs
    riccati_steps: float  # steps of the Riccati recursion, horizon / dt
    guide_cells: float  # 3-D cells of the guide path's grid
    flight_steps: float  # physics steps x UAVs
    log_samples: float  # flight.npz samples x UAVs
    memory: float  # bytes, the largest stage plus the terrain every stage keeps

    def summary(self) -> str:
        return (
            f"{self.uavs} UAVs, {self.terrain_cells:.3g} terrain nodes, {self.plan_steps:.3g} "
            f"planner steps, {self.flight_steps:.3g} physics steps, "
            f"{self.memory / GIB:.3g} GiB"
        )


def _whole(x: float, rounding: Any) -> float:
    """``rounding(x)``, or x itself where it is infinite (a 1e-300 m cell over a 1e4 m box): the
    estimate is then above every cap, never an OverflowError."""
    return float(rounding(x)) if math.isfinite(x) else x


def estimate(s: Any) -> Estimate:
    """The cost of scenario ``s`` (a ``contract.scenario.Scenario``) from its keys."""
    w, t, p, f = s.world, s.terrain, s.planner, s.flight
    span = [w.x[1] - w.x[0], w.y[1] - w.y[0], w.z[1] - w.z[0]]
    nx = _whole(span[0] / t.resolution, math.ceil) + 1.0
    ny = _whole(span[1] / t.resolution, math.ceil) + 1.0
    cells = nx * ny
    n_peaks = 0 if t.kind != "peaks" else (len(t.peaks) if t.peaks is not None else t.count)
    u = len(s.uav)
    steps = (p.t_max / p.dt + 1.0) * u
    guide = (
        max(_whole(span[0] / p.grid_xy, math.floor), 1)
        * max(_whole(span[1] / p.grid_xy, math.floor), 1)
        * max(_whole(span[2] / p.grid_z, math.floor), 1)
    )
    physics = p.t_max / f.physics_dt * u
    samples = (p.t_max / f.log_dt + 1.0) * u
    stage = max(
        steps * BYTES_PER_PLAN_STEP,
        guide * BYTES_PER_GUIDE_CELL,
        samples * BYTES_PER_LOG_SAMPLE,
    )
    return Estimate(
        uavs=u,
        terrain_cells=cells,
        terrain_work=cells * max(n_peaks, 1),
        plan_steps=steps,
        riccati_steps=p.horizon / p.dt,
        guide_cells=float(guide),
        flight_steps=physics,
        log_samples=samples,
        memory=cells * BYTES_PER_CELL + stage,
    )


def _over(what: str, value: float, cap_key: str, cap: float, key: str) -> ScenarioError:
    return ScenarioError(
        f"{what} is {value:.3g}, above the cap of {cap:.3g} (raise [caps] {cap_key} to run it "
        "on purpose)",
        key=key,
    )


def _steps_key(s: Any, default_t_max: float = 4000.0, default_dt: float = 0.1) -> str:
    """The key that makes the planner's step count large: ``t_max`` or ``dt``."""
    return (
        "[planner] t_max"
        if s.planner.t_max / default_t_max > default_dt / s.planner.dt
        else ("[planner] dt")
    )


def check_costs(s: Any) -> Estimate:
    """Refuse a scenario whose estimated work is above its ``[caps]``; return the estimate."""
    c, e = s.caps, estimate(s)
    peaks_key = "[terrain] peaks" if s.terrain.peaks is not None else "[terrain] count"
    # (what is counted, the estimate's and the cap's field, the scenario key that drives it)
    checks = (
        ("the number of UAVs", "uavs", "[[uav]]"),
        ("the terrain grid over the box (nodes)", "terrain_cells", "[terrain] resolution"),
        ("peaks x terrain nodes", "terrain_work", peaks_key),
        (f"t_max / dt x {e.uavs} UAVs (planner steps, at most)", "plan_steps", _steps_key(s)),
        ("horizon / dt (steps of the Riccati recursion)", "riccati_steps", "[planner] horizon"),
        ("the guide path's grid (cells)", "guide_cells", "[planner] grid_xy"),
        (
            f"t_max / physics_dt x {e.uavs} UAVs (physics steps, at most)",
            "flight_steps",
            "[flight] physics_dt",
        ),
    )
    for what, name, key in checks:
        if getattr(e, name) > getattr(c, name):
            raise _over(what, getattr(e, name), name, getattr(c, name), key)
    if e.memory > c.memory_gb * GIB:
        raise ScenarioError(
            f"the estimated memory is {e.memory / GIB:.3g} GiB ({e.summary()}), above the cap "
            f"of {c.memory_gb:g} GiB (raise [caps] memory_gb to run it on purpose)",
            key="[caps] memory_gb",
        )
    return e


def check_frames(caps: Caps, seconds: float, fps: float, width: int, height: int) -> None:
    """Refuse a video above the frame caps (``--video-*`` options, named as the key)."""
    frames = seconds * fps
    if frames > caps.frames:
        raise _over(
            "--video-seconds x --video-fps (frames)", frames, "frames", caps.frames, "--video-fps"
        )
    if width * height > caps.frame_pixels:
        raise _over(
            "the frame's pixels", width * height, "frame_pixels", caps.frame_pixels, "--video-size"
        )

"""The still views of a run: ``overview.png`` and ``formation_close.png`` at the steady time."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from contract.atomic import atomic_path

from ..figures.series import field_of, formation_error_series
from .camera import formation_pose, overview_pose
from .overlays import blend, legend_overlay, text_overlay
from .scene import SceneRenderer
from .style import RenderStyle
from .terrain import scene_fovy
from .track import Track, targets_at

if TYPE_CHECKING:
    import mujoco

__all__ = ["render_views", "steady_time"]


STEADY_ERROR = 10.0  # m: a still view of the formation wants every wingman this near its slot


def steady_time(plan: Any, setup: Any = None) -> float:
    """s: the middle of the longest stretch where every wingman is scored (formed, not excused;
    ``harness.figures.formation_error_series``) and within ``STEADY_ERROR`` of its slot."""
    s = formation_error_series(plan, setup)
    t = s.t
    if not len(s.names):
        return float(t[len(t) // 2])
    near = np.nan_to_num(s.error, nan=np.inf) <= STEADY_ERROR
    ok = np.concatenate([[False], (s.scored & near).all(axis=0), [False]])
    edges = np.flatnonzero(np.diff(ok.astype(int)))
    if not len(edges):
        return float(t[len(t) // 2])
    starts, ends = edges[::2], edges[1::2]
    j = int(np.argmax(ends - starts))
    return float(t[(starts[j] + ends[j] - 1) // 2])


def render_views(
    setup: Any,
    plan: Any,
    flight: Any,
    out_dir: str | Path,
    *,
    model: mujoco.MjModel | None = None,
    width: int = 1280,
    height: int = 720,
) -> list[Path]:
    """``overview.png`` (the whole terrain, zones, every planned path, the UAVs mid-flight) and
    ``formation_close.png`` (the formation in steady flight, flown trails, virtual targets),
    written into ``out_dir`` (a run's ``figures/``). flight None renders the plan itself.
    """
    out = Path(out_dir)
    scenario = setup.scenario
    source = plan if flight is None else flight
    when = steady_time(plan, setup)
    planned = np.asarray(field_of(plan, "p"), float)
    targets = targets_at(plan, when)
    paths = []
    track = Track(source, 2)
    fallback = np.asarray(scenario.target.position, float)[:2]
    fovy = float(model.vis.global_.fovy) if model is not None else scene_fovy()
    nearest = min(  # the terrain is drawn for the closer of the two views
        overview_pose(setup, fovy=fovy, aspect=width / height).distance,
        formation_pose(
            track.state(when)[0], track.heading(when, fallback), fovy=fovy, aspect=width / height
        ).distance,
    )
    with SceneRenderer(
        setup,
        model,
        width=width,
        height=height,
        style=RenderStyle(samples=4),
        terrain_distance=nearest,
    ) as r:
        legend = legend_overlay(list(scenario.names), size=max(10, height // 45))
        views = (("overview.png", "overview", False), ("formation_close.png", "follow", True))
        for name, camera, close in views:
            img = r.frame(
                source,
                when,
                camera=camera,
                planned=planned,
                flown=close,
                targets=targets if close else None,
                labels=close,
            )
            blend(img, text_overlay(f"t = {when:.1f} s", max(10, height // 32)), 10, 10)
            paths.append(_write_png(out / name, blend(img, legend, -10, 10)))
    return paths


def _write_png(path: Path, img: np.ndarray) -> Path:
    import imageio.v3 as iio

    with atomic_path(path) as tmp:
        iio.imwrite(tmp, img, extension=".png")
    return path

"""The path figures of a run: terrain, no-fly zones, planned and flown paths, starts, target.

- ``paths_topdown.png`` (``draw_paths_topdown``): the top view over terrain contours;
- ``paths_3d.png`` (``draw_paths_3d``): the same in 3-D over the terrain (Figs. 12, 15-17, 19).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.patches import Circle, Rectangle

from terrain.heightfield import grid_height

from .series import field_of
from .style import TERRAIN_CMAP, new_figure, save_figure, uav_color
from .surface import surface_of

__all__ = ["draw_paths_3d", "draw_paths_topdown"]


def _zone_geometry(zone: Any) -> tuple[str, float, float, float]:
    kind = str(field_of(zone, "kind"))
    cx, cy = (float(c) for c in field_of(zone, "center"))
    return kind, cx, cy, float(field_of(zone, "radius"))


def draw_paths_topdown(
    setup: Any, plan: Any, flight: Any, names: tuple[str, ...], path: Path
) -> Path:
    scenario = field_of(setup, "scenario")
    world = field_of(scenario, "world")
    ratio = 1.0 if world is None else (world.y[1] - world.y[0]) / (world.x[1] - world.x[0])
    fig = new_figure(9.5, float(np.clip(7.5 * ratio + 1.0, 5.0, 12.0)))
    ax = fig.subplots()
    surface = surface_of(setup)
    if surface is not None:
        cs = ax.contourf(surface.x, surface.y, surface.z, levels=16, cmap=TERRAIN_CMAP, alpha=0.85)
        ax.contour(
            surface.x, surface.y, surface.z, levels=cs.levels, colors="k", linewidths=0.3, alpha=0.5
        )
        fig.colorbar(cs, ax=ax, shrink=0.7, label="terrain height (m)")
    for zone in field_of(scenario, "zones", ()) or ():
        kind, cx, cy, r = _zone_geometry(zone)
        if kind == "radar":
            ax.add_patch(
                Circle((cx, cy), r, facecolor="red", alpha=0.2, edgecolor="darkred", lw=1.2)
            )
        else:
            ax.add_patch(
                Circle((cx, cy), r, facecolor="none", edgecolor="navy", hatch="//", lw=1.2)
            )
        ax.text(cx, cy, kind, ha="center", va="center", fontsize=8)
    if world is not None:
        (x0, x1), (y0, y1) = world.x, world.y
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, edgecolor="0.3", lw=0.8))
        pad = 0.03 * max(x1 - x0, y1 - y0)
        ax.set_xlim(x0 - pad, x1 + pad)
        ax.set_ylim(y0 - pad, y1 + pad)
    p_plan = np.asarray(field_of(plan, "p"), float)
    p_flown = None if flight is None else np.asarray(field_of(flight, "p"), float)
    for i, name in enumerate(names):
        c = uav_color(i)
        ax.plot(p_plan[i, :, 0], p_plan[i, :, 1], color=c, lw=1.0, ls="--", alpha=0.9)
        if p_flown is not None:
            ax.plot(p_flown[i, :, 0], p_flown[i, :, 1], color=c, lw=1.4, label=name)
        else:
            ax.plot([], [], color=c, lw=1.4, label=name)
        ax.plot(*p_plan[i, 0, :2], "o", color=c, mec="k", ms=7)
    target = field_of(field_of(scenario, "target"), "position")
    if target is not None:
        ax.plot(target[0], target[1], "*", color="gold", mec="k", ms=16, label="target")
    ax.plot([], [], color="k", ls="--", lw=1.0, label="planned")
    if p_flown is not None:
        ax.plot([], [], color="k", lw=1.4, label="flown (MuJoCo)")
    ax.plot([], [], "o", color="w", mec="k", label="start")
    ax.set_aspect("equal")
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    ax.set_title("Paths, top view: terrain, no-fly zones, planned and flown")
    ax.legend(loc="upper left", fontsize=8, ncols=2, framealpha=0.85)
    return save_figure(fig, path)


def draw_paths_3d(setup: Any, plan: Any, flight: Any, names: tuple[str, ...], path: Path) -> Path:
    scenario = field_of(setup, "scenario")
    fig = new_figure(10, 8)
    ax = fig.add_subplot(projection="3d")
    surface = surface_of(setup)
    if surface is not None:
        sy = max(1, len(surface.y) // 70)
        sx = max(1, len(surface.x) // 70)
        X, Y = np.meshgrid(surface.x[::sx], surface.y[::sy])
        ax.plot_surface(
            X,
            Y,
            np.asarray(surface.z)[::sy, ::sx],
            cmap=TERRAIN_CMAP,
            alpha=0.55,
            linewidth=0,
            antialiased=False,
            rstride=1,
            cstride=1,
        )
    _zones_3d(ax, scenario, surface)
    p_plan = np.asarray(field_of(plan, "p"), float)
    p_flown = None if flight is None else np.asarray(field_of(flight, "p"), float)
    for i, name in enumerate(names):
        c = uav_color(i)
        ax.plot(*p_plan[i].T, color=c, lw=1.0, ls="--")
        if p_flown is not None:
            ax.plot(*p_flown[i].T, color=c, lw=1.4, label=name)
        else:
            ax.plot([], [], [], color=c, label=name)
        ax.scatter(*p_plan[i, 0], color=c, edgecolor="k", s=30)
    target = field_of(field_of(scenario, "target"), "position")
    if target is not None:
        ax.scatter(*target, marker="*", color="gold", edgecolor="k", s=200, label="target")
    world = field_of(scenario, "world")
    if world is not None:
        ax.set_xlim(*world.x)
        ax.set_ylim(*world.y)
        ax.set_zlim(*world.z)
        ax.set_box_aspect(
            (world.x[1] - world.x[0], world.y[1] - world.y[0], 1.5 * (world.z[1] - world.z[0]))
        )
    ax.view_init(elev=28, azim=-115)
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    ax.set_zlabel("z up (m)")
    ax.set_title("Paths over the terrain (dashed: planned, solid: flown)")
    ax.legend(loc="upper left", fontsize=8)
    return save_figure(fig, path)


def _zones_3d(ax, scenario: Any, surface: Any) -> None:
    """The no-fly zones as wireframes: radar domes on the terrain, weather cylinders."""
    ang = np.linspace(0, 2 * np.pi, 40)
    for zone in field_of(scenario, "zones", ()) or ():
        kind, cx, cy, r = _zone_geometry(zone)
        if kind == "radar":
            base = float(grid_height(surface, cx, cy)) if surface is not None else 0.0
            u, w = np.meshgrid(ang, np.linspace(0, np.pi / 2, 8))
            ax.plot_wireframe(
                cx + r * np.cos(u) * np.cos(w),
                cy + r * np.sin(u) * np.cos(w),
                base + r * np.sin(w),
                color="darkred",
                lw=0.4,
                alpha=0.6,
            )
        else:
            z0, z1 = field_of(zone, "z", (0.0, 0.0))
            u, zz = np.meshgrid(ang, np.linspace(z0, z1, 6))
            ax.plot_wireframe(
                cx + r * np.cos(u), cy + r * np.sin(u), zz, color="navy", lw=0.4, alpha=0.6
            )

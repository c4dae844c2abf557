"""The path figures of a run: terrain, no-fly zones, planned and flown paths, starts, target.

- ``paths_topdown.png`` (``paths_topdown_figure``): the top view over terrain contours (a
  colour bar only where the terrain has relief; flat ground says its height instead);
- ``paths_3d.png`` (``paths_3d_figure``): the same in 3-D over the terrain (Figs. 12, 15-17,
  19), the surface drawn first and the paths above it (``computed_zorder=False``).

Planned and flown differ by style in both (``style.PLANNED_STYLE``: thin dashed,
``style.FLOWN_STYLE``: a wide translucent band), each with its own legend entry.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Rectangle

from terrain.heightfield import grid_height

from .series import field_of
from .style import (
    FLAT_TERRAIN,
    FLOWN_STYLE,
    FONT,
    PLANNED_STYLE,
    TERRAIN_CMAP,
    legend_outside,
    new_figure,
    uav_color,
)
from .surface import surface_of

__all__ = ["path_legend", "paths_3d_figure", "paths_topdown_figure"]

Z_SURFACE, Z_ZONES, Z_PATHS, Z_MARKS = 1, 2, 5, 6  # draw order: terrain under zones under paths


def _zone_geometry(zone: Any) -> tuple[str, float, float, float]:
    kind = str(field_of(zone, "kind"))
    cx, cy = (float(c) for c in field_of(zone, "center"))
    return kind, cx, cy, float(field_of(zone, "radius"))


def path_legend(names: tuple[str, ...], flown: bool, target: bool) -> list[Line2D]:
    """The legend entries of a path view: each UAV's colour, planned, flown, start, target."""
    out = [Line2D([], [], color=uav_color(i), lw=2.0, label=n) for i, n in enumerate(names)]
    out.append(Line2D([], [], color="k", label="planned (dashed)", **PLANNED_STYLE))
    if flown:
        out.append(Line2D([], [], color="k", label="flown in MuJoCo (band)", **FLOWN_STYLE))
    out.append(Line2D([], [], ls="", marker="o", color="w", mec="k", label="start"))
    if target:
        out.append(Line2D([], [], ls="", marker="*", color="gold", mec="k", ms=12, label="target"))
    return out


def _terrain_topdown(fig, ax, setup: Any) -> None:
    """Contours of the terrain, with a colour bar where it has relief; else a note of its height."""
    surface = surface_of(setup)
    if surface is None:
        return
    z = np.asarray(surface.z, float)
    if float(np.ptp(z)) <= FLAT_TERRAIN:
        ax.set_facecolor(TERRAIN_CMAP(0.0))
        ax.text(0.99, 0.01, f"flat terrain at z = {float(z.mean()):.3g} m", ha="right",
                va="bottom", transform=ax.transAxes, fontsize=FONT["note"],
                bbox={"facecolor": "w", "alpha": 0.8, "lw": 0})  # fmt: skip
        return
    cs = ax.contourf(surface.x, surface.y, z, levels=16, cmap=TERRAIN_CMAP, alpha=0.85)
    ax.contour(surface.x, surface.y, z, levels=cs.levels, colors="k", linewidths=0.3, alpha=0.5)
    fig.colorbar(cs, ax=ax, shrink=0.7, location="bottom", label="terrain height (m)")


def _zones_topdown(ax, scenario: Any) -> None:
    for zone in field_of(scenario, "zones", ()) or ():
        kind, cx, cy, r = _zone_geometry(zone)
        if kind == "radar":
            patch = Circle((cx, cy), r, facecolor="red", alpha=0.2, edgecolor="darkred", lw=1.2)
        else:
            patch = Circle((cx, cy), r, facecolor="none", edgecolor="navy", hatch="//", lw=1.2)
        ax.add_patch(patch)
        ax.text(cx, cy, kind, ha="center", va="center", fontsize=FONT["note"])


def paths_topdown_figure(setup: Any, plan: Any, flight: Any, names: tuple[str, ...]) -> Figure:
    scenario = field_of(setup, "scenario")
    world = field_of(scenario, "world")
    ratio = 1.0 if world is None else (world.y[1] - world.y[0]) / (world.x[1] - world.x[0])
    fig = new_figure(11, float(np.clip(7.5 * ratio + 1.5, 5.0, 12.0)))
    ax = fig.subplots()
    _terrain_topdown(fig, ax, setup)
    _zones_topdown(ax, scenario)
    if world is not None:
        (x0, x1), (y0, y1) = world.x, world.y
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, edgecolor="0.3", lw=0.8))
        pad = 0.03 * max(x1 - x0, y1 - y0)
        ax.set_xlim(x0 - pad, x1 + pad)
        ax.set_ylim(y0 - pad, y1 + pad)
    p_plan = np.asarray(field_of(plan, "p"), float)
    p_flown = None if flight is None else np.asarray(field_of(flight, "p"), float)
    for i in range(len(names)):
        c = uav_color(i)
        if p_flown is not None:
            ax.plot(p_flown[i, :, 0], p_flown[i, :, 1], color=c, zorder=Z_PATHS, **FLOWN_STYLE)
        ax.plot(p_plan[i, :, 0], p_plan[i, :, 1], color=c, zorder=Z_PATHS, **PLANNED_STYLE)
        ax.plot(*p_plan[i, 0, :2], "o", color=c, mec="k", ms=7, zorder=Z_MARKS)
    target = field_of(field_of(scenario, "target"), "position")
    if target is not None:
        ax.plot(target[0], target[1], "*", color="gold", mec="k", ms=16, zorder=Z_MARKS)
    ax.set_aspect("equal")
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    ax.set_title("Paths, top view: terrain, no-fly zones, planned and flown",
                 fontsize=FONT["title"] + 1)  # fmt: skip
    legend_outside(ax, handles=path_legend(names, p_flown is not None, target is not None))
    return fig


def paths_3d_figure(setup: Any, plan: Any, flight: Any, names: tuple[str, ...]) -> Figure:
    scenario = field_of(setup, "scenario")
    fig = new_figure(11, 8)
    ax = fig.add_subplot(projection="3d", computed_zorder=False)
    surface = surface_of(setup)
    if surface is not None:
        sy = max(1, len(surface.y) // 70)
        sx = max(1, len(surface.x) // 70)
        X, Y = np.meshgrid(surface.x[::sx], surface.y[::sy])
        ax.plot_surface(X, Y, np.asarray(surface.z)[::sy, ::sx], cmap=TERRAIN_CMAP, alpha=0.45,
                        linewidth=0, antialiased=False, rstride=1, cstride=1, zorder=Z_SURFACE)  # fmt: skip
    _zones_3d(ax, scenario, surface)
    p_plan = np.asarray(field_of(plan, "p"), float)
    p_flown = None if flight is None else np.asarray(field_of(flight, "p"), float)
    for i in range(len(names)):
        c = uav_color(i)
        if p_flown is not None:
            ax.plot(*p_flown[i].T, color=c, zorder=Z_PATHS, **FLOWN_STYLE)
        ax.plot(*p_plan[i].T, color=c, zorder=Z_PATHS, **PLANNED_STYLE)
        ax.scatter(*p_plan[i, 0], color=c, edgecolor="k", s=30, zorder=Z_MARKS)
    target = field_of(field_of(scenario, "target"), "position")
    if target is not None:
        ax.scatter(*target, marker="*", color="gold", edgecolor="k", s=200, zorder=Z_MARKS)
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
    ax.zaxis.set_rotate_label(False)  # else "z up (m)" reads "(m) dn z" from this side
    ax.set_zlabel("z up (m)", rotation=90)
    ax.set_title("Paths over the terrain: planned (dashed) and flown (band)",
                 fontsize=FONT["title"] + 1)  # fmt: skip
    fig.legend(handles=path_legend(names, p_flown is not None, target is not None),
               loc="outside right upper", fontsize=FONT["legend"])  # fmt: skip
    return fig


def _zones_3d(ax, scenario: Any, surface: Any) -> None:
    """The no-fly zones as wireframes: radar domes on the terrain, weather cylinders."""
    ang = np.linspace(0, 2 * np.pi, 40)
    for zone in field_of(scenario, "zones", ()) or ():
        kind, cx, cy, r = _zone_geometry(zone)
        if kind == "radar":
            base = float(grid_height(surface, cx, cy)) if surface is not None else 0.0
            u, w = np.meshgrid(ang, np.linspace(0, np.pi / 2, 8))
            x, y, z = (
                cx + r * np.cos(u) * np.cos(w),
                cy + r * np.sin(u) * np.cos(w),
                base + r * np.sin(w),
            )
            color = "darkred"
        else:
            z0, z1 = field_of(zone, "z", (0.0, 0.0))
            u, z = np.meshgrid(ang, np.linspace(z0, z1, 6))
            x, y, color = cx + r * np.cos(u), cy + r * np.sin(u), "navy"
        ax.plot_wireframe(x, y, z, color=color, lw=0.4, alpha=0.6, zorder=Z_ZONES)

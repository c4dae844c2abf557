"""The paper's figures of one run (PAPER.md section 4), drawn with matplotlib's Agg backend.

``draw_figures(scenario, plan, flight, metrics, out_dir)`` writes into ``out_dir`` (a run's
``figures/`` folder) and returns the paths it wrote:

- ``formation_error.png``: |p_i - T*_i| of each wingman from the plan (Figs. 13, 18), steps
  before the wingman formed and steps inside a repulsion range shaded, the bound drawn, and an
  inset amplifying the formed part (the "amplifying part" of Fig. 13);
- ``tracking_error.png``: |flight.p - flight.ref_p| per UAV (Figs. 14, 19) and the leader's error
  per axis (Fig. 20), the bound drawn;
- ``flying_state.png``: horizontal and vertical speed and acceleration per UAV (Figs. 10, 14, 21),
  flown (solid) and planned (faint), the limits dashed;
- ``paths_topdown.png``: terrain contours, zones, planned and flown paths, starts and target;
- ``paths_3d.png``: the same in 3-D over the terrain (Figs. 12, 15-17, 19).

No pyplot: each figure is a ``matplotlib.figure.Figure`` on its own Agg canvas, so nothing global
changes and drawing is safe off the main thread. Colours per UAV come from ``uav_color``, the one
palette shared with the MuJoCo renders (``harness.render``) and the video. Every file is written
through ``contract.atomic.atomic_path``. The series drawn come from helpers (``formation_error_series``
and the others) that use the definitions of ``harness.metrics``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Rectangle

from contract.atomic import atomic_path
from terrain.scenario_world import world_of

__all__ = [
    "PALETTE",
    "FormationSeries",
    "bound_limit",
    "draw_figures",
    "flying_state_series",
    "formation_error_series",
    "tracking_error_series",
    "uav_color",
]

# matplotlib's tab10: distinct on white, on terrain and on a dark sky. UAV i gets PALETTE[i % 10].
PALETTE = (
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#d62728",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#7f7f7f",
    "#bcbd22",
    "#17becf",
)
DPI = 100
BOUND_STYLE = {"color": "crimson", "linestyle": "--", "linewidth": 1.3}
LIMIT_STYLE = {"color": "black", "linestyle": "--", "linewidth": 1.0}
# matplotlib's "terrain" without its blue (sea) end: the lowest ground is green, not water
TERRAIN_CMAP = ListedColormap(colormaps["terrain"](np.linspace(0.25, 1.0, 256)), name="land")


def uav_color(i: int) -> tuple[float, float, float]:
    """RGB in [0, 1] of UAV ``i`` (0 = the leader), the same in every figure, render and video."""
    h = PALETTE[i % len(PALETTE)]
    return tuple(int(h[k : k + 2], 16) / 255.0 for k in (1, 3, 5))  # type: ignore[return-value]


def _get(obj: Any, name: str, default: Any = None) -> Any:
    """A field of a result object or a mapping (an ``np.load`` of plan.npz, a dict)."""
    if obj is None:
        return default
    if isinstance(obj, Mapping) or hasattr(obj, "files"):
        return obj[name] if name in obj else default
    return getattr(obj, name, default)


@dataclass(frozen=True)
class FormationSeries:
    """The formation error of the wingmen (U-1 rows), as scored in ``harness.metrics``."""

    t: np.ndarray  # (N,) s, plan time
    names: tuple[str, ...]  # the wingmen
    error: np.ndarray  # (W, N) m, |plan.p[i] - plan.target[i]|
    before_formed: np.ndarray  # (W, N) bool, t < formed_time (all True if it never formed)
    influence: np.ndarray  # (W, N) bool, inside an obstacle's or a UAV's repulsion range
    scored: np.ndarray  # (W, N) bool, neither of the above: what the bound applies to


def formation_error_series(plan: Any) -> FormationSeries:
    """|p_i - T*_i| of each wingman over plan time, with the masks of what is not scored.

    A wingman whose ``formed_time`` is NaN never formed: every step counts as before forming
    for the shading (``harness.metrics`` then scores it from its start, so ``scored`` is
    ``~influence`` there). Missing ``influence`` / ``formed_time`` mean none / from the start.
    """
    t = np.asarray(_get(plan, "t"), float)
    p = np.asarray(_get(plan, "p"), float)
    target = np.asarray(_get(plan, "target"), float)
    if p.shape != target.shape or p.ndim != 3 or p.shape[1] != t.shape[0]:
        raise ValueError(
            f"plan.p {p.shape} and plan.target {target.shape} must be (U, N={t.shape[0]}, 3)"
        )
    names = tuple(
        str(n) for n in np.asarray(_get(plan, "names", [f"uav{i}" for i in range(len(p))]))
    )
    err = np.linalg.norm(p - target, axis=-1)[1:]
    influence = _get(plan, "influence")
    influence = np.zeros(p.shape[:2], bool) if influence is None else np.asarray(influence, bool)
    formed = _get(plan, "formed_time")
    formed = np.full(len(p), -np.inf) if formed is None else np.asarray(formed, float)
    before = t[None, :] < np.where(np.isnan(formed), np.inf, formed)[:, None]
    scored_from = np.where(np.isnan(formed), -np.inf, formed)
    scored = (t[None, :] >= scored_from[:, None]) & ~influence
    return FormationSeries(t, names[1:], err, before[1:], influence[1:], scored[1:])


def tracking_error_series(flight: Any) -> tuple[np.ndarray, np.ndarray]:
    """(M,) s and (U, M) m: |flight.p - flight.ref_p|, NaN after a UAV's crash."""
    t = np.asarray(_get(flight, "t"), float)
    err = np.linalg.norm(
        np.asarray(_get(flight, "p"), float) - np.asarray(_get(flight, "ref_p"), float), axis=-1
    )
    crash = _get(flight, "crash_time")
    if crash is not None:
        crash = np.asarray(crash, float)
        err = np.where(t[None, :] > np.where(np.isnan(crash), np.inf, crash)[:, None], np.nan, err)
    return t, err


def flying_state_series(source: Any) -> dict[str, np.ndarray]:
    """Speeds and accelerations of a plan or a flight: keys t (T,), vh, vz, ah, az (U, T).

    vh = |v_xy|, vz = v_z (m/s); ah = |a_xy|, az = a_z (m/s², kinematic: no gravity). A plan
    carries ``a``; a flight's acceleration is the time derivative of its logged velocity.
    """
    t = np.asarray(_get(source, "t"), float)
    v = np.asarray(_get(source, "v"), float)
    a = _get(source, "a")
    a = np.gradient(v, t, axis=1) if a is None else np.asarray(a, float)
    return {
        "t": t,
        "vh": np.linalg.norm(v[..., :2], axis=-1),
        "vz": v[..., 2],
        "ah": np.linalg.norm(a[..., :2], axis=-1),
        "az": a[..., 2],
    }


def bound_limit(metrics: Mapping | None, name: str, fallback: float | None = None) -> float | None:
    """The ``limit`` of the row ``name`` of ``metrics["bounds"]``, else ``fallback``."""
    for row in (metrics or {}).get("bounds", []) or []:
        if row.get("name") == name and row.get("limit") is not None:
            return float(row["limit"])
    return fallback


def _new_figure(width_in: float, height_in: float) -> Figure:
    fig = Figure(figsize=(width_in, height_in), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: Path) -> Path:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=DPI, format="png")
    return path


def _shade(ax, t: np.ndarray, mask: np.ndarray, **style) -> None:
    if mask.any():
        ax.fill_between(
            t,
            0,
            1,
            where=mask,
            transform=ax.get_xaxis_transform(),
            step="mid",
            linewidth=0,
            **style,
        )


def _bound_line(ax, value: float | None, label: str) -> None:
    if value is not None:
        ax.axhline(value, label=label, **BOUND_STYLE)


def draw_formation_error(plan: Any, bound: float | None, path: Path) -> Path:
    s = formation_error_series(plan)
    n = max(len(s.names), 1)
    fig = _new_figure(10, 1.2 + 2.1 * n)
    fig.suptitle("Formation error of the wingmen, |p_i − T*_i| (plan)")
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    if not s.names:
        axes[0].text(
            0.5,
            0.5,
            "no wingmen: nothing to draw",
            ha="center",
            va="center",
            transform=axes[0].transAxes,
        )
    for w, (ax, name) in enumerate(zip(axes, s.names, strict=False)):
        e = s.error[w]
        _shade(ax, s.t, s.before_formed[w], color="0.85", label="before formed")
        _shade(
            ax,
            s.t,
            s.influence[w] & ~s.before_formed[w],
            color="orange",
            alpha=0.35,
            label="in a repulsion range",
        )
        ax.plot(s.t, e, color=uav_color(w + 1), lw=1.1, label=name)
        _bound_line(ax, bound, f"bound {bound:g} m" if bound is not None else "")
        ax.set_ylabel("error (m)")
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", fontsize=8, ncols=4)
        scored = s.scored[w]
        if scored.any():
            ins = ax.inset_axes((0.52, 0.24, 0.46, 0.58))
            first = s.t[np.argmax(scored)]
            _shade(ins, s.t, s.influence[w] & ~s.before_formed[w], color="orange", alpha=0.35)
            ins.plot(s.t, np.where(scored, e, np.nan), color=uav_color(w + 1), lw=1.0)
            top = float(np.nanmax(np.where(scored, e, np.nan)))
            ins.set_ylim(0, 1.25 * max(top, bound or 0.0, 1e-3))
            ins.set_xlim(first, s.t[-1])
            _bound_line(ins, bound, "")
            ins.set_title(f"formed, outside repulsion: max {top:.2f} m", fontsize=8, pad=3)
            ins.tick_params(labelsize=7)
            ins.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    return _save(fig, path)


def draw_tracking_error(
    flight: Any, bound: float | None, names: tuple[str, ...], path: Path
) -> Path:
    t, err = tracking_error_series(flight)
    fig = _new_figure(10, 7)
    ax, ax_axes = fig.subplots(2, 1, sharex=True, height_ratios=(3, 2))
    fig.suptitle("Path-following error in MuJoCo, |p − p_ref|")
    for i, name in enumerate(names):
        ax.plot(t, err[i], color=uav_color(i), lw=1.0, label=name)
    crash = _get(flight, "crash_time")
    if crash is not None:
        for i, ct in enumerate(np.asarray(crash, float)):
            if np.isfinite(ct):
                ax.axvline(ct, color=uav_color(i), lw=1.0, ls=":", label=f"{names[i]} crashed")
    _bound_line(ax, bound, f"bound {bound:g} m" if bound is not None else "")
    # log scale: a start-up transient of metres and a steady error of millimetres both show
    positive = err[np.isfinite(err) & (err > 0)]
    ax.set_yscale("log")
    if positive.size:
        low = max(float(np.percentile(positive, 1)), 1e-6)
        ax.set_ylim(0.5 * low, 2.0 * max(float(positive.max()), bound or 0.0))
    ax.set_ylabel("error (m, log scale)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="upper right", fontsize=8, ncols=3)
    d = np.asarray(_get(flight, "p"), float)[0] - np.asarray(_get(flight, "ref_p"), float)[0]
    for k, (axis, style) in enumerate(zip("xyz", ("-", "--", ":"), strict=True)):
        ax_axes.plot(t, d[:, k], color=uav_color(0), ls=style, lw=1.0, label=f"{axis}")
    ax_axes.axhline(0.0, color="0.5", lw=0.6)
    ax_axes.set_title(f"{names[0]} (leader): error per axis, p − p_ref", fontsize=10)
    ax_axes.set_ylabel("error (m)")
    ax_axes.set_xlabel("time (s)")
    ax_axes.grid(alpha=0.3)
    ax_axes.legend(loc="upper right", fontsize=8, ncols=3)
    return _save(fig, path)


def draw_flying_state(
    plan: Any, flight: Any, limits: Any, names: tuple[str, ...], path: Path
) -> Path:
    planned = flying_state_series(plan)
    flown = flying_state_series(flight) if flight is not None else None
    fig = _new_figure(12, 7.5)
    fig.suptitle(
        "Flying state: speed and acceleration"
        + (" (solid: flown in MuJoCo, faint: planned)" if flown else " (planned)")
    )
    axes = fig.subplots(2, 2, sharex=True)
    panels = (  # key, quantity, unit, limit, limit on |value| (signed quantity)
        ("vh", "horizontal speed |v_xy|", "m/s", _get(limits, "v_horizontal"), False),
        ("vz", "vertical speed v_z", "m/s", _get(limits, "v_vertical"), True),
        ("ah", "horizontal acceleration |a_xy|", "m/s²", _get(limits, "a_horizontal"), False),
        ("az", "vertical acceleration a_z", "m/s²", _get(limits, "a_vertical"), True),
    )
    for ax, (key, quantity, unit, limit, signed) in zip(axes.ravel(), panels, strict=True):
        for i, name in enumerate(names):
            c = uav_color(i)
            if flown is not None:
                ax.plot(planned["t"], planned[key][i], color=c, lw=0.8, alpha=0.35)
                ax.plot(flown["t"], flown[key][i], color=c, lw=0.9, label=name)
            else:
                ax.plot(planned["t"], planned[key][i], color=c, lw=0.9, label=name)
        if limit is not None:
            ax.axhline(limit, label=f"limit {limit:g} {unit}", **LIMIT_STYLE)
            if signed:
                ax.axhline(-limit, **LIMIT_STYLE)
        label = f"{quantity} ({unit})"
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time (s)")
    axes[0, 0].legend(loc="lower right", fontsize=8, ncols=3)
    return _save(fig, path)


def _surface(scenario: Any):
    world = None if scenario is None else world_of(scenario)
    return None if world is None else _get(world, "surface")


def _zone_geometry(zone: Any) -> tuple[str, float, float, float]:
    kind = str(_get(zone, "kind"))
    cx, cy = (float(c) for c in _get(zone, "center"))
    return kind, cx, cy, float(_get(zone, "radius"))


def surface_height(surface: Any, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear height (m) of a surface grid (``.x (nx,) .y (ny,) .z (ny, nx)``) at x, y,
    clamped to the grid outside it."""
    from scipy.interpolate import RegularGridInterpolator

    interp = RegularGridInterpolator(
        (np.asarray(surface.y, float), np.asarray(surface.x, float)),
        np.asarray(surface.z, float),
    )
    x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
    gx, gy = np.asarray(surface.x, float), np.asarray(surface.y, float)
    pts = np.stack([np.clip(y.ravel(), gy[0], gy[-1]), np.clip(x.ravel(), gx[0], gx[-1])], -1)
    return interp(pts).reshape(x.shape)  # outside the grid: the nearest edge (as terrain/)


def draw_paths_topdown(
    scenario: Any, plan: Any, flight: Any, names: tuple[str, ...], path: Path
) -> Path:
    world = _get(scenario, "world")
    ratio = 1.0 if world is None else (world.y[1] - world.y[0]) / (world.x[1] - world.x[0])
    fig = _new_figure(9.5, float(np.clip(7.5 * ratio + 1.0, 5.0, 12.0)))
    ax = fig.subplots()
    surface = _surface(scenario)
    if surface is not None:
        cs = ax.contourf(surface.x, surface.y, surface.z, levels=16, cmap=TERRAIN_CMAP, alpha=0.85)
        ax.contour(
            surface.x, surface.y, surface.z, levels=cs.levels, colors="k", linewidths=0.3, alpha=0.5
        )
        fig.colorbar(cs, ax=ax, shrink=0.7, label="terrain height (m)")
    for zone in _get(scenario, "zones", ()) or ():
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
    p_plan = np.asarray(_get(plan, "p"), float)
    p_flown = None if flight is None else np.asarray(_get(flight, "p"), float)
    for i, name in enumerate(names):
        c = uav_color(i)
        ax.plot(p_plan[i, :, 0], p_plan[i, :, 1], color=c, lw=1.0, ls="--", alpha=0.9)
        if p_flown is not None:
            ax.plot(p_flown[i, :, 0], p_flown[i, :, 1], color=c, lw=1.4, label=name)
        else:
            ax.plot([], [], color=c, lw=1.4, label=name)
        ax.plot(*p_plan[i, 0, :2], "o", color=c, mec="k", ms=7)
    target = _get(_get(scenario, "target"), "position")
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
    return _save(fig, path)


def draw_paths_3d(
    scenario: Any, plan: Any, flight: Any, names: tuple[str, ...], path: Path
) -> Path:
    fig = _new_figure(10, 8)
    ax = fig.add_subplot(projection="3d")
    surface = _surface(scenario)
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
    ang = np.linspace(0, 2 * np.pi, 40)
    for zone in _get(scenario, "zones", ()) or ():
        kind, cx, cy, r = _zone_geometry(zone)
        if kind == "radar":
            base = float(surface_height(surface, cx, cy)) if surface is not None else 0.0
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
            z0, z1 = _get(zone, "z", (0.0, 0.0))
            u, zz = np.meshgrid(ang, np.linspace(z0, z1, 6))
            ax.plot_wireframe(
                cx + r * np.cos(u), cy + r * np.sin(u), zz, color="navy", lw=0.4, alpha=0.6
            )
    p_plan = np.asarray(_get(plan, "p"), float)
    p_flown = None if flight is None else np.asarray(_get(flight, "p"), float)
    for i, name in enumerate(names):
        c = uav_color(i)
        ax.plot(*p_plan[i].T, color=c, lw=1.0, ls="--")
        if p_flown is not None:
            ax.plot(*p_flown[i].T, color=c, lw=1.4, label=name)
        else:
            ax.plot([], [], [], color=c, label=name)
        ax.scatter(*p_plan[i, 0], color=c, edgecolor="k", s=30)
    target = _get(_get(scenario, "target"), "position")
    if target is not None:
        ax.scatter(*target, marker="*", color="gold", edgecolor="k", s=200, label="target")
    world = _get(scenario, "world")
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
    return _save(fig, path)


def draw_figures(
    scenario: Any, plan: Any, flight: Any, metrics: Mapping | None, out_dir: str | Path
) -> list[Path]:
    """Draw the run's figures into ``out_dir`` (created); return the paths written.

    flight may be None (a plan alone): tracking_error.png is then skipped and the flying state
    is the plan's. Bound lines come from ``metrics["bounds"]`` (else ``scenario.bounds``).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = tuple(str(n) for n in np.asarray(_get(plan, "names", _get(scenario, "names"))))
    bounds = _get(scenario, "bounds")
    form_bound = bound_limit(metrics, "formation_error_max", _get(bounds, "formation_error_max"))
    track_bound = bound_limit(metrics, "tracking_error_max", _get(bounds, "tracking_error_max"))
    paths = [draw_formation_error(plan, form_bound, out / "formation_error.png")]
    if flight is not None:
        paths.append(draw_tracking_error(flight, track_bound, names, out / "tracking_error.png"))
    paths.append(
        draw_flying_state(plan, flight, _get(scenario, "limits"), names, out / "flying_state.png")
    )
    paths.append(draw_paths_topdown(scenario, plan, flight, names, out / "paths_topdown.png"))
    paths.append(draw_paths_3d(scenario, plan, flight, names, out / "paths_3d.png"))
    return paths

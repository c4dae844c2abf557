"""The time-series figures of a run: formation error, tracking error, flying state.

Each ``*_figure`` function returns the ``matplotlib.figure.Figure`` (``draw.run_figures`` saves
them), so a test reads the drawn artists back.

- ``formation_error.png`` (``formation_error_figure``): per wingman, on the left its distance
  to its rigid Eq. 8 slot as the harness rebuilds it over the whole plan (Figs. 13, 18), the
  samples before forming and the excused ones shaded by reason (each its own colour and hatch),
  a stall hatched, the planner's own steering error as a dotted diagnostic, the bound drawn; on
  the right the scored samples alone on their own scale (the "amplifying part" of Fig. 13);
- ``tracking_error.png`` (``tracking_error_figure``): |flight.p - flight.ref_p| per UAV (Figs.
  14, 19) and the leader's error per axis (Fig. 20, one colour per axis), the bound drawn;
- ``flying_state.png`` (``flying_state_figure``): horizontal and vertical speed and acceleration
  per UAV (Figs. 10, 14, 21), flown (solid) and planned (dashed, faint), the limits dashed.

Every legend stands outside its axes (``style.legend_outside``): none covers data.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from .series import field_of, flying_state_series, formation_error_series, tracking_error_series
from .style import (
    AXIS_COLORS,
    BEFORE_FORMED,
    EXCUSE_STYLES,
    FONT,
    LIMIT_STYLE,
    STALL_STYLE,
    add_bound_line,
    legend_outside,
    new_figure,
    shade_spans,
    uav_color,
)

__all__ = ["flying_state_figure", "formation_error_figure", "tracking_error_figure"]


def _score_marks(scores: Any) -> tuple[dict[str, float | None], Any]:
    """Each wingman's own planned p95 by name, and the plan's stall, of ``scores`` (or none)."""
    if scores is None:
        return {}, None
    p95 = {u.name: u.planned.formation_error_p95 for u in scores.per_uav if u.planned is not None}
    return p95, scores.stalled_at


def formation_error_figure(
    plan: Any, bound: float | None, setup: Any = None, scores: Any = None
) -> Figure:
    """Each wingman's distance to its rigid slot (left) and its scored samples (right); from
    ``scores`` (a ``Scores``) each wingman's own p95 in its label and the plan's stall marked."""
    s = formation_error_series(plan, setup)
    p95, stall = _score_marks(scores)
    n = max(len(s.names), 1)
    fig = new_figure(14, 1.4 + 2.3 * n)
    what = (
        "distance to the rigid Eq. 8 slot, |p_i − T*_i|"
        if s.rigid
        else "planner's own steering error |p_i − plan.target_i| (no scenario: slots not rebuilt)"
    )
    fig.suptitle(f"Formation error of the wingmen (plan): {what}", fontsize=FONT["title"] + 1)
    grid = fig.subplots(n, 2, sharex="col", squeeze=False, width_ratios=(3, 2))
    if not s.names:
        grid[0, 0].text(0.5, 0.5, "no wingmen: nothing to draw", ha="center", va="center",
                        transform=grid[0, 0].transAxes)  # fmt: skip
        grid[0, 1].set_visible(False)
    for w, name in enumerate(s.names):
        _formation_row(grid[w, 0], s, w, bound, stall, p95.get(name))
        _scored_panel(grid[w, 1], s, w, bound)
        _row_legend(grid[w, 0], grid[w, 1])
    for ax in grid.ravel():
        ax.set_xlabel("time (s)", fontsize=FONT["label"])
    return fig


def _row_legend(left, right) -> None:
    """One legend per wingman, right of its scored panel: the entries of both panels, once."""
    entries: dict[str, Any] = {}
    for ax in (left, right):
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            entries.setdefault(label, handle)
    if entries:
        legend_outside(right, handles=list(entries.values()), labels=list(entries))


def _formation_row(ax, s, w: int, bound, stall, own: float | None) -> None:
    """One wingman's whole error: spans, stall, rigid error, steering, bound; legend outside."""
    shade_spans(ax, s.t, s.before_formed[w], **BEFORE_FORMED)
    for reason, mask in s.excused.items():
        color, hatch, label = EXCUSE_STYLES[reason]
        shade_spans(ax, s.t, mask[w] & ~s.before_formed[w], facecolor=color, alpha=0.3,
                    hatch=hatch, edgecolor=color, label=label)  # fmt: skip
    if stall is not None:
        ax.axvspan(stall.time, stall.time + stall.duration, label="stalled: no progress",
                   **STALL_STYLE)  # fmt: skip
    label = f"{s.names[w]}: to rigid slot" + ("" if own is None else f" (its p95 {own:.3g} m)")
    ax.plot(s.t, s.error[w], color=uav_color(w + 1), lw=1.1, label=label)
    if s.rigid and s.steering is not None:
        ax.plot(s.t, s.steering[w], color="k", lw=0.8, ls=":",
                label="planner's own steering error (diagnostic)")  # fmt: skip
    add_bound_line(ax, bound, f"bound {bound:g} m" if bound is not None else "")
    ax.set_ylabel(f"{s.names[w]} error (m)")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)


def _scored_panel(ax, s, w: int, bound) -> None:
    """The scored samples (formed, not excused) of one wingman on their own scale."""
    scored = s.scored[w]
    e = np.where(scored, s.error[w], np.nan)
    ax.set_ylabel("scored error (m)")
    ax.grid(alpha=0.3)
    if not scored.any():
        ax.text(0.5, 0.5, "no scored sample (never formed, or all excused)", ha="center",
                va="center", transform=ax.transAxes, fontsize=FONT["note"])  # fmt: skip
        return
    top = float(np.nanmax(e))
    ax.plot(s.t, e, color=uav_color(w + 1), lw=1.0)
    add_bound_line(ax, bound, f"bound {bound:g} m" if bound is not None else "")
    ax.set_ylim(0, 1.25 * max(top, bound or 0.0, 1e-3))
    ax.set_xlim(s.t[np.argmax(scored)], s.t[-1])
    ax.set_title(f"scored samples (formed, not excused): max {top:.3g} m", fontsize=FONT["label"])


def tracking_error_figure(flight: Any, bound: float | None, names: tuple[str, ...]) -> Figure:
    t, err = tracking_error_series(flight)
    fig = new_figure(11, 7)
    ax, ax_axes = fig.subplots(2, 1, sharex=True, height_ratios=(3, 2))
    fig.suptitle("Path-following error in MuJoCo, |p − p_ref|", fontsize=FONT["title"] + 1)
    for i, name in enumerate(names):
        ax.plot(t, err[i], color=uav_color(i), lw=1.0, label=name)
    crash = field_of(flight, "crash_time")
    if crash is not None:
        for i, ct in enumerate(np.asarray(crash, float)):
            if np.isfinite(ct):
                ax.axvline(ct, color=uav_color(i), lw=1.0, ls=":", label=f"{names[i]} crashed")
    add_bound_line(ax, bound, f"bound {bound:g} m" if bound is not None else "")
    # log scale: a start-up transient of metres and a steady error of millimetres both show
    positive = err[np.isfinite(err) & (err > 0)]
    ax.set_yscale("log")
    if positive.size:
        low = max(float(np.percentile(positive, 1)), 1e-6)
        ax.set_ylim(0.5 * low, 2.0 * max(float(positive.max()), bound or 0.0))
    ax.set_ylabel("error (m, log scale)")
    ax.set_xlabel("time (s)", fontsize=FONT["label"])
    ax.grid(alpha=0.3, which="both")
    legend_outside(ax)
    d = (
        np.asarray(field_of(flight, "p"), float)[0]
        - np.asarray(field_of(flight, "ref_p"), float)[0]
    )
    for k, axis in enumerate("xyz"):
        ax_axes.plot(t, d[:, k], color=AXIS_COLORS[k], lw=0.9, label=f"{axis} error")
    ax_axes.axhline(0.0, color="0.5", lw=0.6)
    ax_axes.set_title(f"{names[0]} (leader): error per axis, p − p_ref", fontsize=FONT["title"])
    ax_axes.set_ylabel("error (m)")
    ax_axes.set_xlabel("time (s)")
    ax_axes.grid(alpha=0.3)
    legend_outside(ax_axes)
    return fig


def flying_state_figure(plan: Any, flight: Any, limits: Any, names: tuple[str, ...]) -> Figure:
    planned = flying_state_series(plan)
    flown = flying_state_series(flight) if flight is not None else None
    fig = new_figure(13, 7.5)
    fig.suptitle(
        "Flying state: speed and acceleration"
        + (" (solid: flown in MuJoCo, dashed: planned)" if flown else " (planned)"),
        fontsize=FONT["title"] + 1,
    )
    axes = fig.subplots(2, 2, sharex=True)
    panels = (  # key, quantity, unit, limit, limit on |value| (signed quantity)
        ("vh", "horizontal speed |v_xy|", "m/s", field_of(limits, "v_horizontal"), False),
        ("vz", "vertical speed v_z", "m/s", field_of(limits, "v_vertical"), True),
        ("ah", "horizontal acceleration |a_xy|", "m/s²", field_of(limits, "a_horizontal"), False),
        ("az", "vertical acceleration a_z", "m/s²", field_of(limits, "a_vertical"), True),
    )
    for ax, (key, quantity, unit, limit, signed) in zip(axes.ravel(), panels, strict=True):
        for i in range(len(names)):
            c = uav_color(i)
            ax.plot(planned["t"], planned[key][i], color=c, lw=0.9,
                    **({"alpha": 0.5, "ls": "--"} if flown is not None else {}))  # fmt: skip
            if flown is not None:
                ax.plot(flown["t"], flown[key][i], color=c, lw=0.9)
        if limit is not None:
            ax.axhline(limit, **LIMIT_STYLE)
            if signed:
                ax.axhline(-limit, **LIMIT_STYLE)
        ax.set_ylabel(f"{quantity} ({unit})")
        ax.grid(alpha=0.3)
    for ax in axes.ravel():
        ax.set_xlabel("time (s)", fontsize=FONT["label"])
    handles = [Line2D([], [], color=uav_color(i), lw=1.4, label=n) for i, n in enumerate(names)]
    if flown is not None:
        handles += [Line2D([], [], color="0.3", lw=0.9, label="flown (MuJoCo)"),
                    Line2D([], [], color="0.3", lw=0.9, ls="--", alpha=0.5, label="planned")]  # fmt: skip
    handles.append(Line2D([], [], label="limit (±)", **LIMIT_STYLE))
    legend_outside(axes[0, 1], handles=handles)
    return fig

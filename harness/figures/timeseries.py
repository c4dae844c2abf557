"""The time-series figures of a run: formation error, tracking error, flying state.

- ``formation_error.png`` (``draw_formation_error``): the distance of each planned wingman to
  its rigid Eq. 8 slot as the harness rebuilds it (Figs. 13, 18), the samples before forming and
  the excused ones shaded by reason, the planner's own steering error as a dotted diagnostic,
  the bound drawn, and an inset amplifying the scored part (the "amplifying part" of Fig. 13);
- ``tracking_error.png`` (``draw_tracking_error``): |flight.p - flight.ref_p| per UAV (Figs. 14,
  19) and the leader's error per axis (Fig. 20), the bound drawn;
- ``flying_state.png`` (``draw_flying_state``): horizontal and vertical speed and acceleration per
  UAV (Figs. 10, 14, 21), flown (solid) and planned (faint), the limits dashed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .series import field_of, flying_state_series, formation_error_series, tracking_error_series
from .style import LIMIT_STYLE, add_bound_line, new_figure, save_figure, shade_spans, uav_color

__all__ = ["draw_flying_state", "draw_formation_error", "draw_tracking_error"]


EXCUSE_COLORS = {"terrain": "tab:brown", "zone": "orange", "uav": "tab:purple", "box": "0.55"}
EXCUSE_LABELS = {
    "terrain": "excused: near the terrain",
    "zone": "excused: near a no-fly zone",
    "uav": "excused: near another UAV",
    "box": "excused: slot outside the box",
}


def _score_marks(scores: Any) -> tuple[dict[str, float | None], Any]:
    """Each wingman's own planned p95 by name, and the plan's stall, of ``scores`` (or none)."""
    if scores is None:
        return {}, None
    p95 = {u.name: u.planned.formation_error_p95 for u in scores.per_uav if u.planned is not None}
    return p95, scores.stalled_at


def draw_formation_error(
    plan: Any, bound: float | None, path: Path, setup: Any = None, scores: Any = None
) -> Path:
    """Each wingman's distance to its rigid slot; from ``scores`` (a ``Scores``) each wingman's
    own p95 in its label and the plan's stall, if it stalled, marked."""
    s = formation_error_series(plan, setup)
    p95, stall = _score_marks(scores)
    n = max(len(s.names), 1)
    fig = new_figure(10, 1.2 + 2.1 * n)
    what = (
        "distance to the rigid Eq. 8 slot, |p_i − T*_i|"
        if s.rigid
        else ("planner's own steering error |p_i − plan.target_i| (no scenario: slots not rebuilt)")
    )
    fig.suptitle(f"Formation error of the wingmen (plan): {what}")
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
        shade_spans(ax, s.t, s.before_formed[w], color="0.85", label="before formed (+ hold)")
        for reason, mask in s.excused.items():
            shade_spans(
                ax,
                s.t,
                mask[w] & ~s.before_formed[w],
                color=EXCUSE_COLORS[reason],
                alpha=0.3,
                label=EXCUSE_LABELS[reason],
            )
        own = p95.get(name)
        label = f"{name}: to rigid slot" + ("" if own is None else f" (its p95 {own:.3g} m)")
        ax.plot(s.t, e, color=uav_color(w + 1), lw=1.1, label=label)
        if stall is not None:
            ax.axvspan(stall.time, stall.time + stall.duration, facecolor="none",
                       edgecolor="tab:red", hatch="//", lw=0.0, label="stalled: no progress")  # fmt: skip
        if s.rigid and s.steering is not None:
            ax.plot(
                s.t,
                s.steering[w],
                color="k",
                lw=0.8,
                ls=":",
                label="planner's own steering error (diagnostic)",
            )
        add_bound_line(ax, bound, f"bound {bound:g} m" if bound is not None else "")
        ax.set_ylabel("error (m)")
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", fontsize=7, ncols=3)
        _scored_inset(ax, s.t, e, s.scored[w], bound, uav_color(w + 1))
    axes[-1].set_xlabel("time (s)")
    return save_figure(fig, path)


def _scored_inset(ax, t: np.ndarray, e: np.ndarray, scored: np.ndarray, bound, color) -> None:
    """An inset of the scored samples (formed, not excused), when there are any."""
    if not scored.any():
        return
    ins = ax.inset_axes((0.52, 0.24, 0.46, 0.58))
    first = t[np.argmax(scored)]
    ins.plot(t, np.where(scored, e, np.nan), color=color, lw=1.0)
    top = float(np.nanmax(np.where(scored, e, np.nan)))
    ins.set_ylim(0, 1.25 * max(top, bound or 0.0, 1e-3))
    ins.set_xlim(first, t[-1])
    add_bound_line(ins, bound, "")
    ins.set_title(f"scored (formed, not excused): max {top:.2f} m", fontsize=8, pad=3)
    ins.tick_params(labelsize=7)
    ins.grid(alpha=0.3)


def draw_tracking_error(
    flight: Any, bound: float | None, names: tuple[str, ...], path: Path
) -> Path:
    t, err = tracking_error_series(flight)
    fig = new_figure(10, 7)
    ax, ax_axes = fig.subplots(2, 1, sharex=True, height_ratios=(3, 2))
    fig.suptitle("Path-following error in MuJoCo, |p − p_ref|")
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
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="upper right", fontsize=8, ncols=3)
    d = (
        np.asarray(field_of(flight, "p"), float)[0]
        - np.asarray(field_of(flight, "ref_p"), float)[0]
    )
    for k, (axis, style) in enumerate(zip("xyz", ("-", "--", ":"), strict=True)):
        ax_axes.plot(t, d[:, k], color=uav_color(0), ls=style, lw=1.0, label=f"{axis}")
    ax_axes.axhline(0.0, color="0.5", lw=0.6)
    ax_axes.set_title(f"{names[0]} (leader): error per axis, p − p_ref", fontsize=10)
    ax_axes.set_ylabel("error (m)")
    ax_axes.set_xlabel("time (s)")
    ax_axes.grid(alpha=0.3)
    ax_axes.legend(loc="upper right", fontsize=8, ncols=3)
    return save_figure(fig, path)


def draw_flying_state(
    plan: Any, flight: Any, limits: Any, names: tuple[str, ...], path: Path
) -> Path:
    planned = flying_state_series(plan)
    flown = flying_state_series(flight) if flight is not None else None
    fig = new_figure(12, 7.5)
    fig.suptitle(
        "Flying state: speed and acceleration"
        + (" (solid: flown in MuJoCo, faint: planned)" if flown else " (planned)")
    )
    axes = fig.subplots(2, 2, sharex=True)
    panels = (  # key, quantity, unit, limit, limit on |value| (signed quantity)
        ("vh", "horizontal speed |v_xy|", "m/s", field_of(limits, "v_horizontal"), False),
        ("vz", "vertical speed v_z", "m/s", field_of(limits, "v_vertical"), True),
        ("ah", "horizontal acceleration |a_xy|", "m/s²", field_of(limits, "a_horizontal"), False),
        ("az", "vertical acceleration a_z", "m/s²", field_of(limits, "a_vertical"), True),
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
    return save_figure(fig, path)

"""``formation_shape.png`` (``formation_shape_figure``): the formation's shape, seen from above.

At ``SNAPSHOTS`` times spread from the moment every wingman has formed (the end of its forming
hold, as ``scoring.rigid`` judges it) to the end of the plan, one panel each: the planned UAVs
(filled circles), their rigid Eq. 8 slots T*_i = p_L + R S_i (hollow squares, rebuilt by
``series.formation_error_series`` from the scenario), the flown UAVs at the same time (crosses),
a line from each wingman to its slot, and the leader's heading (its planned velocity) as an
arrow. All panels share one scale, centred on the leader, in world metres.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from .series import field_of, formation_error_series
from .style import FONT, new_figure, uav_color

__all__ = ["SNAPSHOTS", "formation_shape_figure", "snapshot_indices"]

SNAPSHOTS = 5  # panels: enough to see the shape turn with the path, few enough to read
MARGIN = 1.35  # panel half-width over the farthest UAV or slot from the leader
MIN_HALF_WIDTH = 10.0  # m, the smallest panel half-width (a formation collapsed on its leader)


def snapshot_indices(before_formed: np.ndarray, count: int = SNAPSHOTS) -> tuple[np.ndarray, bool]:
    """Sample indices (<= count, distinct) from the first one at which every wingman has formed
    to the last; (indices over the whole plan, False) if some wingman never formed."""
    n = before_formed.shape[-1]
    done = ~before_formed.any(axis=0) if before_formed.size else np.ones(n, bool)
    formed = bool(done.any())
    first = int(np.argmax(done)) if formed else 0
    return np.unique(np.linspace(first, n - 1, count).round().astype(int)), formed


def formation_shape_figure(setup: Any, plan: Any, flight: Any, names: tuple[str, ...]) -> Figure:
    s = formation_error_series(plan, setup)
    t = s.t
    p = np.asarray(field_of(plan, "p"), float)
    slots = s.slots if s.slots is not None else np.asarray(field_of(plan, "target"), float)[1:]
    idx, formed = snapshot_indices(s.before_formed)
    flown = _flown_at(flight, t[idx])
    heading = np.gradient(p[0], t, axis=0)[:, :2]
    reach = np.hypot(*(np.concatenate([p[:, idx], slots[:, idx]]) - p[0, idx]).T[:2])
    half = max(MARGIN * float(np.nanmax(reach, initial=0.0)), MIN_HALF_WIDTH)
    fig = new_figure(3.3 * len(idx) + 2.6, 4.6)
    axes = fig.subplots(1, len(idx), squeeze=False)[0]
    for ax, k, f in zip(axes, idx, flown, strict=True):
        _snapshot(ax, p[:, k], slots[:, k], f, heading[k], half)
        ax.set_title(f"t = {t[k]:.0f} s", fontsize=FONT["title"])
    what = "rigid Eq. 8 slots" if s.rigid else "the planner's own targets (no scenario)"
    when = "after every wingman formed" if formed else "a wingman never formed: whole plan"
    fig.suptitle(f"Formation shape, top view: planned UAVs and {what} ({when})",
                 fontsize=FONT["title"] + 1)  # fmt: skip
    fig.legend(handles=_legend(names, flight is not None, s.rigid), loc="outside right upper",
               fontsize=FONT["legend"])  # fmt: skip
    return fig


def _flown_at(flight: Any, times: np.ndarray) -> list[np.ndarray | None]:
    """(U, 2) flown positions at each time (linear in the log), or None without a flight."""
    if flight is None:
        return [None] * len(times)
    ft = np.asarray(field_of(flight, "t"), float)
    fp = np.asarray(field_of(flight, "p"), float)
    xy = [[np.interp(times, ft, fp[u, :, a]) for a in range(2)] for u in range(len(fp))]
    return list(np.transpose(np.asarray(xy), (2, 0, 1)))


def _snapshot(ax, p: np.ndarray, slots: np.ndarray, flown, heading: np.ndarray, half: float):
    """One panel: p (U, 3) planned, slots (W, 3), flown (U, 2) or None, heading (2,) m/s."""
    lead = p[0, :2]
    for w in range(len(slots)):
        c = uav_color(w + 1)
        ax.plot(*np.c_[p[w + 1, :2], slots[w, :2]], color=c, lw=0.8, ls=":", zorder=2)
        ax.plot(*slots[w, :2], ls="", marker="s", ms=11, mfc="none", mec=c, mew=1.6,
                zorder=3, gid="slot")  # fmt: skip
    for u in range(len(p)):
        ax.plot(*p[u, :2], ls="", marker="o", ms=7, color=uav_color(u), mec="k", zorder=4,
                gid="uav")  # fmt: skip
        if flown is not None:
            ax.plot(*flown[u], ls="", marker="x", ms=7, color="k", zorder=5, gid="flown")
    speed = float(np.hypot(*heading))
    if speed > 0:
        tip = lead + 0.6 * half * heading / speed
        ax.annotate("", xy=tuple(tip), xytext=tuple(lead), zorder=6, gid="heading",
                    arrowprops={"arrowstyle": "-|>", "color": "k", "lw": 1.4})  # fmt: skip
    ax.set_xlim(lead[0] - half, lead[0] + half)
    ax.set_ylim(lead[1] - half, lead[1] + half)
    ax.set_aspect("equal")
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    ax.grid(alpha=0.3)
    ax.tick_params(labelsize=FONT["tick"])


def _legend(names: tuple[str, ...], flown: bool, rigid: bool) -> list[Line2D]:
    out = [Line2D([], [], ls="", marker="o", color=uav_color(i), mec="k", label=f"{n} (planned)")
           for i, n in enumerate(names)]  # fmt: skip
    slot = "rigid Eq. 8 slot" if rigid else "planner's target"
    out.append(Line2D([], [], ls="", marker="s", mfc="none", mec="k", ms=9, label=slot))
    if flown:
        out.append(Line2D([], [], ls="", marker="x", color="k", label="flown in MuJoCo"))
    out.append(Line2D([], [], color="k", marker=">", ms=5, label="leader heading"))
    return out

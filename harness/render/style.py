"""How runs are drawn in the renders and the video: sizes in pixels, trails, MSAA, shadows."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["RenderStyle"]


@dataclass(frozen=True)
class RenderStyle:
    """How runs are drawn. Sizes in pixels stay constant on screen whatever the distance."""

    marker_px: float = 7.0  # px, radius of a UAV's marker sphere
    arrow_px: float = 26.0  # px, length of its heading arrow
    trail_points: int = 120  # at most this many points per UAV per trail (decimated)
    flown_px: float = 2.5  # px, width of a flown trail
    planned_px: float = 1.5  # px, width of a planned path
    planned_alpha: float = 0.45  # opacity of a planned path
    labels: bool = True  # UAV names beside the markers
    shadows: bool = False  # see the module docstring
    samples: int = 0  # MSAA of the offscreen buffer; MuJoCo's default 4 doubles a llvmpipe frame
    terrain_clearance: float = 60.0  # m, the follow camera stays this far above the surface

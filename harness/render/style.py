"""How runs are drawn in the renders and the video: sizes in pixels, trails, MSAA, shadows."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["TERRAIN_FLAT_RGBA", "VIDEO_STYLE", "RenderStyle"]

# the textured terrain's mean colour in a lit frame of the complex video (111, 131, 87 of 255
# over a stretch of it), as the flat terrain's rgba gives it under the same lights
TERRAIN_FLAT_RGBA = (0.371, 0.437, 0.298, 1.0)


@dataclass(frozen=True)
class RenderStyle:
    """How runs are drawn. Sizes in pixels stay constant on screen whatever the distance."""

    marker_px: float = 7.0  # px, radius of a UAV's marker sphere
    arrow_px: float = 26.0  # px, length of its heading arrow
    trail_points: int = 120  # at most this many points per UAV per trail (even strides)
    # px: with a known nearest camera distance, trails and planned paths are instead simplified
    # (Douglas-Peucker) to within this many pixels there: the complex video's 5 x 14,781
    # samples become 321 points a path set, against 600 at even strides 6.8 m off
    line_px: float = 0.5
    flown_px: float = 2.5  # px, width of a flown trail
    planned_px: float = 1.5  # px, width of a planned path
    planned_alpha: float = 0.45  # opacity of a planned path
    labels: bool = True  # UAV names beside the markers
    drop_lines: bool = True  # each UAV's vertical line to the terrain and its shadow (altitude)
    drop_px: float = 1.5  # px, width of a drop line
    shadow_px: float = 5.0  # px, radius of the dark disc under each UAV on the terrain
    slot_px: float = 6.0  # px, radius of a wingman's rigid-slot sphere (translucent)
    goal: bool = True  # the mission's target point (gold) and its drop line
    goal_px: float = 9.0  # px, radius of the target's sphere
    shadows: bool = False  # see the module docstring
    samples: int = 0  # MSAA of the offscreen buffer; MuJoCo's default 4 doubles a llvmpipe frame
    terrain_clearance: float = 60.0  # m, the follow camera stays this far above the surface
    # px: the renders' terrain may be decimated until it is this many pixels (of the nearest
    # camera distance) from the full one: 4 px keeps every 2nd node of the complex scenario's
    # 25 m grid in its video (4.1 m at most, 1.2 m a pixel at 795 m) for 2/3 of a frame's cost
    terrain_px: float = 4.0
    # the sky of a scene the renderer builds: "bands" (harness.render.sky: flat strips coloured
    # as the skybox's gradient, about 2 ms of CPU a 960 x 540 frame) or "skybox" (MuJoCo's,
    # 12-15 ms); a model given to the renderer keeps its own skybox
    sky: str = "bands"
    # px: with a known nearest camera distance, UAV bodies smaller than this there are not
    # drawn (their markers are); 0 draws them all
    body_min_px: float = 1.0
    # the terrain of a scene the renderer builds: its checker texture (true), or one flat colour,
    # the textured terrain's mean in a lit frame (false, TERRAIN_FLAT_RGBA). llvmpipe's
    # mipmapped texture sampling costs about 6.4 ms of CPU a 960 x 540 frame, a quarter of the
    # frame: the video (VIDEO_STYLE) draws the terrain flat, the still views textured
    terrain_texture: bool = True

    def __post_init__(self) -> None:
        if self.sky not in ("bands", "skybox"):
            raise ValueError(f"RenderStyle.sky must be 'bands' or 'skybox', got {self.sky!r}")


VIDEO_STYLE = RenderStyle(terrain_texture=False)  # flight.mp4's (harness.render.video)

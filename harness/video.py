"""``flight.mp4``: the flight rendered offscreen (``harness.render``), sped up, as H.264.

The mission is resampled to ``seconds * fps`` frames at evenly spaced mission times, so it
lasts about ``seconds`` whatever its length (a 1,000 s mission at the defaults plays ~17x).
Only those frames are rendered. The camera follows the formation (``camera_track``:
every UAV in view, smoothed over about one second of video, kept above the terrain); the
planned paths are drawn faint, the flown paths so far solid, the virtual targets T*_i as small
spheres. The mission time, the speed-up and a legend of the UAV colours are burned into each
frame (text rasterised with Pillow, matplotlib's own dependency, with matplotlib's DejaVu font;
the legend once, the clock per frame: ~0.1 ms). Frames go straight to ffmpeg
(``imageio_ffmpeg.write_frames``, libx264, yuv420p) into a temporary file beside ``path``,
renamed on success; an interrupted render leaves nothing under ``path``.

Defaults: 960x540 at 24 fps, chosen by ``scripts/bench_render.py`` on 2 CPU cores with Mesa's
llvmpipe (see DEFAULT_* below). Pass width=1280, height=720 for the scene's full buffer.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from contract.atomic import atomic_path
from terrain.scenario_world import world_of

from .figures import _get, surface_height, uav_color
from .render import CameraPose, RenderStyle, SceneRenderer, _Track, formation_pose

__all__ = [
    "DEFAULT_FPS",
    "DEFAULT_HEIGHT",
    "DEFAULT_WIDTH",
    "blend",
    "camera_track",
    "legend_overlay",
    "render_video",
    "text_overlay",
]

# Measured end to end by scripts/bench_render.py (render and encoder sharing 2 cores, llvmpipe,
# MSAA off, the complex scene): 1280x720 costs 82-135 ms a frame, 960x540 38-80 ms (the range
# is the machine's load). 960x540 at 24 fps: 1,440 frames for a 60 s video, ~1-2 min whatever
# the mission's length; markers and text are sized in pixels, so they stay readable.
DEFAULT_WIDTH = 960  # px
DEFAULT_HEIGHT = 540  # px
DEFAULT_FPS = 24  # frames per second of video
PRESET = "veryfast"  # libx264: half the CPU of "medium" (45 -> 21 ms a 720p frame here), same size
SMOOTH_VIDEO_S = 1.0  # s of video over which the follow camera is smoothed (Gaussian sigma)


@functools.lru_cache(maxsize=8)
def _font(size: int):
    from matplotlib import font_manager
    from PIL import ImageFont

    return ImageFont.truetype(font_manager.findfont("DejaVu Sans"), size)


def text_overlay(text: str, size: int = 20) -> np.ndarray:
    """(h, w, 4) uint8 RGBA: white ``text`` on a translucent dark box."""
    from PIL import Image, ImageDraw

    font = _font(size)
    left, top, right, bottom = font.getbbox(text)
    pad = size // 3
    img = Image.new("RGBA", (right - left + 2 * pad, bottom - top + 2 * pad), (0, 0, 0, 140))
    ImageDraw.Draw(img).text((pad - left, pad - top), text, font=font, fill=(255, 255, 255, 255))
    return np.asarray(img)


def legend_overlay(names: Sequence[str], size: int = 16) -> np.ndarray:
    """(h, w, 4) uint8 RGBA: one line per UAV, a swatch of its colour and its name."""
    from PIL import Image, ImageDraw

    font = _font(size)
    line = int(size * 1.4)
    pad = size // 2
    width = max(int(font.getlength(str(n))) for n in names) + line + 2 * pad
    img = Image.new("RGBA", (width, line * len(names) + 2 * pad - (line - size)), (0, 0, 0, 140))
    draw = ImageDraw.Draw(img)
    for i, name in enumerate(names):
        y = pad + i * line
        rgb = tuple(int(255 * c) for c in uav_color(i))
        draw.rectangle((pad, y + 2, pad + size - 4, y + size - 2), fill=(*rgb, 255))
        draw.text((pad + line - 4, y), str(name), font=font, fill=(255, 255, 255, 255))
    return np.asarray(img)


def blend(img: np.ndarray, overlay: np.ndarray, x: int, y: int) -> np.ndarray:
    """Alpha-blend an RGBA overlay onto the RGB ``img`` (in place) with its top-left at x, y
    (negative: from the right / bottom edge); clipped to the image."""
    h, w = img.shape[:2]
    x = x if x >= 0 else w + x - overlay.shape[1]
    y = y if y >= 0 else h + y - overlay.shape[0]
    x0, y0 = max(x, 0), max(y, 0)
    x1, y1 = min(x + overlay.shape[1], w), min(y + overlay.shape[0], h)
    if x1 <= x0 or y1 <= y0:
        return img
    ov = overlay[y0 - y : y1 - y, x0 - x : x1 - x]
    a = ov[..., 3:4].astype(np.float32) / 255.0
    region = img[y0:y1, x0:x1]
    region[:] = (region * (1 - a) + ov[..., :3] * a + 0.5).astype(np.uint8)
    return img


def _targets_at(plan: Any, t: float) -> np.ndarray | None:
    target = _get(plan, "target")
    if target is None:
        return None
    k = int(np.clip(np.searchsorted(np.asarray(_get(plan, "t")), t), 0, np.shape(target)[1] - 1))
    return np.asarray(target[:, k], float)


def camera_track(
    source: Any,
    times: np.ndarray,
    scenario: Any,
    *,
    smooth_s: float = 10.0,
    fovy: float = 45.0,
    aspect: float = 16 / 9,
    style: RenderStyle | None = None,
) -> list[CameraPose]:
    """Follow-camera poses at ``times`` (s), smoothed with a Gaussian of ``smooth_s`` s.

    Every UAV not yet crashed is kept in view. The look-at point and the azimuth (unwrapped)
    are smoothed; the distance is the one that fits the group around the smoothed look-at
    point, widened ahead of need (a running max over +-2 sigma) before smoothing and never
    below need after it. The elevation is then raised where the camera would be under the
    terrain plus ``style.terrain_clearance``.
    """
    style = style or RenderStyle()
    tr = _Track(source, 2)
    fallback = np.asarray(scenario.target.position, float)[:2]
    crash = _get(source, "crash_time")
    crash = np.inf if crash is None else np.nan_to_num(np.asarray(crash, float), nan=np.inf)
    groups, raw = [], []
    for t in times:
        p = tr.state(float(t))[0]
        keep = (crash > t) & np.all(np.isfinite(p), axis=1)  # a crashed UAV is drawn, not followed
        groups.append(p[keep] if np.any(keep) else (groups[-1] if groups else np.zeros((1, 3))))
        raw.append(
            formation_pose(groups[-1], tr.heading(float(t), fallback), fovy=fovy, aspect=aspect)
        )
    look = np.array([r.lookat for r in raw])
    az = np.unwrap(np.radians([r.azimuth for r in raw]))
    el = np.array([r.elevation for r in raw])
    sigma = smooth_s / max(float(np.median(np.diff(times))), 1e-9) if len(times) > 1 else 0.0
    if sigma > 0:
        look, az = _smooth(look, sigma), _smooth(az, sigma)
    need = np.array(
        [
            formation_pose(g, 0.0, fovy=fovy, aspect=aspect, centre=c).distance
            for g, c in zip(groups, look, strict=True)
        ]
    )
    d = np.exp(_smooth_above(np.log(need), sigma))
    surface = _get(world_of(scenario), "surface")
    if surface is not None:
        back = (d * np.cos(np.radians(el)))[:, None] * np.stack([np.cos(az), np.sin(az)], -1)
        cam_xy = look[:, :2] - back
        rise = (
            surface_height(surface, cam_xy[:, 0], cam_xy[:, 1])
            + style.terrain_clearance
            - look[:, 2]
        )
        depression = np.maximum(-el, np.degrees(np.arcsin(np.clip(rise / d, -1.0, 0.97))))
        el = -_smooth_above(depression, sigma)
    return [
        CameraPose(tuple(look[i]), float(d[i]), float(np.degrees(az[i])), float(el[i]))
        for i in range(len(times))
    ]


def _smooth_above(x: np.ndarray, sigma: float) -> np.ndarray:
    """A smooth curve never below ``x`` (N,): a running max over +-2 sigma, smoothed, then
    the max with x (which only shows where x rises faster than the smoothing)."""
    from scipy.ndimage import maximum_filter1d

    if sigma <= 0 or len(x) < 2:
        return x
    return np.maximum(
        _smooth(maximum_filter1d(x, 2 * math.ceil(2 * sigma) + 1, mode="nearest"), sigma), x
    )


def _smooth(a: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian smoothing along axis 0 that keeps straight lines straight up to the ends (pads
    by point reflection about the end values, where "nearest" would bend a steady motion)."""
    from scipy.ndimage import gaussian_filter1d

    n = min(len(a) - 1, math.ceil(4 * sigma))
    padded = np.concatenate([2 * a[:1] - a[n:0:-1], a, 2 * a[-1:] - a[-2 : -n - 2 : -1]])
    return gaussian_filter1d(padded, sigma, axis=0, mode="nearest")[n : n + len(a)]


def render_video(
    scenario: Any,
    plan: Any,
    flight: Any,
    path: str | Path,
    *,
    seconds: float = 60.0,
    fps: int = DEFAULT_FPS,
    width: int = DEFAULT_WIDTH,
    height: int = DEFAULT_HEIGHT,
    progress: Callable[[float], None] | None = None,
    model: Any = None,
    style: RenderStyle | None = None,
    quality: float = 6.0,
) -> Path:
    """Render the flight (the plan if flight is None) to an H.264 MP4 at ``path``; return it.

    seconds: length of the video (the mission is sped up to fit); fps: frames per second;
    width, height: even pixel sizes; progress: called with the fraction done after each frame;
    model: the MuJoCo model (None: ``mjcf.scene.build_model``); quality: ffmpeg's 1-10 scale.
    """
    import imageio_ffmpeg

    if seconds <= 0 or fps <= 0:
        raise ValueError(f"seconds and fps must be positive, got seconds={seconds}, fps={fps}")
    if width % 2 or height % 2:
        raise ValueError(f"H.264 (yuv420p) needs even sizes, got {width} x {height}")
    path = Path(path)
    source = plan if flight is None else flight
    t = np.asarray(_get(source, "t"), float)
    n = max(2, round(seconds * fps))
    times = np.linspace(t[0], t[-1], n)
    speed = (t[-1] - t[0]) / (n / fps)
    planned = None if plan is None else np.asarray(_get(plan, "p"), float)
    legend = legend_overlay(list(scenario.names), size=max(10, height // 45))
    clock_size = max(10, height // 32)
    with SceneRenderer(scenario, model, width=width, height=height, style=style) as r:
        aspect = width / height
        fovy = float(r.model.vis.global_.fovy)
        poses = camera_track(
            source,
            times,
            scenario,
            smooth_s=SMOOTH_VIDEO_S * speed,
            fovy=fovy,
            aspect=aspect,
            style=r.style,
        )
        frame = np.empty((height, width, 3), np.uint8)
        with atomic_path(path) as tmp:
            writer = imageio_ffmpeg.write_frames(
                str(tmp),
                (width, height),
                fps=fps,
                codec="libx264",
                quality=quality,
                macro_block_size=2,
                pix_fmt_out="yuv420p",
                ffmpeg_log_level="error",
                output_params=["-preset", PRESET],
            )
            writer.send(None)
            try:
                for j, when in enumerate(times):
                    r.frame(
                        source,
                        float(when),
                        camera=poses[j],
                        planned=planned,
                        targets=_targets_at(plan, float(when)),
                        out=frame,
                    )
                    blend(
                        frame, text_overlay(f"t = {when:7.1f} s   x{speed:.1f}", clock_size), 10, 10
                    )
                    blend(frame, legend, -10, 10)
                    writer.send(frame)
                    if progress is not None:
                        progress((j + 1) / n)
            finally:
                writer.close()
    return path

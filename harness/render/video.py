"""``flight.mp4``: the flight rendered offscreen (``harness.render.scene``), sped up, as H.264.

The mission is resampled to ``seconds * fps`` frames at evenly spaced mission times, so it
lasts about ``seconds`` whatever its length (a 1,000 s mission at the defaults plays ~17x).
Only those frames are rendered. The camera follows the formation
(``harness.render.camera.camera_track``: every UAV in view, smoothed over about one second of
video, kept above the terrain); the planned paths are drawn faint, the flown paths so far solid,
the virtual targets T*_i as small spheres; each UAV's drop line to the terrain and its shadow,
the scorer's rigid slots (``harness.render.marks``) and the mission's target (gold); the names
placed apart (``overlays.place_labels``); the ground kept in most of the frame
(``harness.render.ground``). The mission time, the speed-up and a legend of the
UAV colours with each wingman's distance to its rigid slot are burned into each frame (``harness.render.overlays``). The terrain is drawn
decimated, and the paths simplified, to what a pixel covers at the nearest camera distance of
the video (``harness.render.terrain``, ``RenderStyle.terrain_px`` and ``line_px``). Frames go
to ffmpeg (``imageio_ffmpeg.write_frames``, libx264 ``ultrafast``, yuv420p) through
``harness.render.encoder`` into a temporary file beside ``path``, renamed on success; an
interrupted render leaves nothing under ``path``.

Defaults: 960x540 at 24 fps, chosen by ``scripts/bench_render.py`` on 2 CPU cores with Mesa's
llvmpipe (see DEFAULT_* below); ``VIDEO_STYLE``: the terrain drawn in one flat colour (its
checker texture costs llvmpipe a quarter of a frame), the sky as flat bands
(``harness.render.sky``), the UAV bodies below a pixel left to their markers. Pass width=1280,
height=720 for the scene's full buffer, ``style=RenderStyle()`` for the textured terrain. The
frames are split over one worker process a core (``harness.render.segments``; ``workers``).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from contract.atomic import atomic_path

from ..figures.series import field_of
from .camera import camera_track
from .encoder import FrameEncoder
from .marks import formation_marks
from .overlays import blend, legend_overlay, text_overlay
from .scene import SceneRenderer
from .segments import available_cores, render_segments
from .style import VIDEO_STYLE, RenderStyle
from .terrain import scene_fovy
from .track import targets_at

__all__ = [
    "DEFAULT_FPS",
    "DEFAULT_HEIGHT",
    "DEFAULT_WIDTH",
    "PRESET",
    "default_workers",
    "error_texts",
    "render_block",
    "render_video",
]

# Measured end to end by scripts/bench_render.py (render and encoder sharing 2 cores, llvmpipe,
# MSAA off, the complex scene): 960x540 costs 36-50 ms a frame with the decimated terrain
# (55 ms with the full one; the range is the machine's load). 960x540 at 24 fps: 1,440 frames
# for a 60 s video whatever the mission's length; markers and text are sized in pixels.
DEFAULT_WIDTH = 960  # px
DEFAULT_HEIGHT = 540  # px
DEFAULT_FPS = 24  # frames per second of video
# libx264's preset: "ultrafast" costs 4.5 ms of CPU a 960x540 frame against 12.4 ms for
# "veryfast" (measured, ffmpeg's own CPU time), for files about twice the size (3.8 MB against
# 1.8 MB for 10 s at the default quality): on 2 cores the CPU, not the file, is what is short
PRESET = "ultrafast"
MAX_WORKERS = 4  # processes of one video at most
MIN_BLOCK = 120  # frames: fewer a worker are rendered in one process
SMOOTH_VIDEO_S = 1.0  # s of video over which the follow camera is smoothed (Gaussian sigma)


def render_video(
    setup: Any,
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
    threaded: bool = False,
    workers: int | None = None,
) -> Path:
    """Render the flight (the plan if flight is None) over the setup (``contract.setup.Setup``)
    to an H.264 MP4 at ``path``; return it.

    seconds: length of the video (the mission is sped up to fit); fps: frames per second;
    width, height: even pixel sizes; progress: called with the fraction done (after each frame,
    or every ``segments.POLL_S`` with workers); model: the MuJoCo model (None: the scene with
    its terrain decimated for the nearest view, ``harness.render.terrain``); quality: ffmpeg's
    1-10 scale; threaded: feed the encoder from its own thread (``harness.render.encoder``;
    measured slower on 2 cores, so not the default); workers: processes rendering contiguous
    blocks of frames (``harness.render.segments``; None: ``default_workers(n)``, 1: this
    process alone; a given ``model`` is always rendered here).
    """
    _check_options(seconds, fps, width, height, workers)
    path = Path(path)
    source = plan if flight is None else flight
    t = np.asarray(field_of(source, "t"), float)
    n = max(2, round(seconds * fps))
    times = np.linspace(t[0], t[-1], n)
    speed = (t[-1] - t[0]) / (n / fps)
    style = style or VIDEO_STYLE
    fovy = float(model.vis.global_.fovy) if model is not None else scene_fovy()
    poses = camera_track(
        source, times, setup, smooth_s=SMOOTH_VIDEO_S * speed, fovy=fovy,
        aspect=width / height, style=style,
    )  # fmt: skip
    job = {
        "setup": setup, "plan": plan, "flight": flight, "model": model, "style": style,
        "times": times, "poses": poses, "speed": speed, "fps": fps, "width": width,
        "height": height, "quality": quality, "threaded": threaded,
        "marks": formation_marks(setup, plan, flight),  # the scorer's slots, computed once
        "nearest": min(p.distance for p in poses),  # the terrain is drawn for the closest view
    }  # fmt: skip
    count = 1 if model is not None else min(n, workers or default_workers(n))
    with atomic_path(path) as tmp:
        if count == 1:
            render_block(job, 0, n, tmp, progress=progress)
        else:
            render_segments(job, tmp, n, count, progress=progress)
    return path


ERRORS_HEADER = "distance to rigid slot"  # what the legend's values are


def error_texts(errors: np.ndarray | None, n: int) -> list[str] | None:
    """The legend's values: "leader", then each wingman's distance to its rigid slot (m)."""
    if errors is None:
        return None
    return [
        "leader",
        *("-" if not np.isfinite(e) else f"{e:.{2 if e < 10 else 1}f} m" for e in errors),
    ][:n]


def _check_options(seconds: float, fps: int, width: int, height: int, workers) -> None:
    if seconds <= 0 or fps <= 0:
        raise ValueError(f"seconds and fps must be positive, got seconds={seconds}, fps={fps}")
    if width % 2 or height % 2:
        raise ValueError(f"H.264 (yuv420p) needs even sizes, got {width} x {height}")
    if workers is not None and workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")


def default_workers(n: int) -> int:
    """Processes for ``n`` frames: one a core (at most ``MAX_WORKERS``), one below
    ``MIN_BLOCK`` frames a worker (a worker's start costs about a second)."""
    return max(1, min(available_cores(), MAX_WORKERS, n // MIN_BLOCK))


def render_block(
    job: dict[str, Any],
    j0: int,
    j1: int,
    out: Path,
    counter: Any = None,
    progress: Callable[[float], None] | None = None,
) -> None:
    """Frames j0..j1-1 of ``job`` (``render_video``'s) to the MP4 ``out``; ``counter.add()``
    (a worker's count, ``harness.render.worker``) or ``progress`` (the fraction of all frames)
    after each."""
    setup, plan, times = job["setup"], job["plan"], job["times"]
    scenario = setup.scenario
    source = plan if job["flight"] is None else job["flight"]
    planned = None if plan is None else np.asarray(field_of(plan, "p"), float)
    width, height, speed = job["width"], job["height"], job["speed"]
    names, marks = list(scenario.names), job.get("marks")
    legend_size = max(10, height // 45)
    clock_size = max(10, height // 32)
    with (
        SceneRenderer(
            setup, job["model"], width=width, height=height, style=job["style"],
            terrain_distance=job["nearest"],
        ) as r,
        FrameEncoder(
            out, width, height, fps=job["fps"], quality=job["quality"], preset=PRESET,
            threaded=job["threaded"],
        ) as encoder,
    ):  # fmt: skip
        for j in range(j0, j1):
            when = float(times[j])
            slots, errors = (None, None) if marks is None else marks.at(when)
            frame = r.frame(
                source,
                when,
                camera=job["poses"][j],
                planned=planned,
                targets=targets_at(plan, when),
                slots=slots,
                out=encoder.buffer(),
            )
            blend(frame, text_overlay(f"t = {when:7.1f} s   x{speed:.1f}", clock_size), 10, 10)
            blend(
                frame,
                legend_overlay(names, legend_size, error_texts(errors, len(names)), ERRORS_HEADER),
                -10,
                10,
            )
            encoder.submit(frame)
            if counter is not None:
                counter.add()
            if progress is not None:
                progress((j + 1) / len(times))

"""Cost of the offscreen renders and of the video, on the complex scenario's real scene.

In one process, one after the other: ms per frame of ``SceneRenderer.frame`` at the video's
default size with the terrain and without it (the heightfield hidden), the same with MuJoCo's
default 4x MSAA (not in --quick), and the H.264 writer's cost per frame (libx264 with the
video's settings, fed frames already rendered). The UAVs fly a synthetic straight formation of
1,000 s (the render cost does not depend on the planner), with the planned paths and the flown
trails drawn as in the video. ``video_ms_per_frame`` times ``render_video`` end to end (a
few seconds of video at its defaults: render and encoder share the CPU), and
``video_s_1000s_mission`` scales it to the default 60 s video, the same for any mission length.
Medians of several frames; on a shared machine, run it when it is quiet.

    python scripts/bench_render.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "complex.toml"


def straight_formation(scenario, duration: float = 1000.0, dt: float = 0.1) -> dict[str, Any]:
    """Each UAV from its start to the target plus a V offset, linearly: t (N,), p, v (U, N, 3)."""
    import numpy as np

    t = np.arange(0.0, duration + dt / 2, dt)
    starts = np.array([u.start for u in scenario.uav], float)
    target = np.asarray(scenario.target.position, float)
    side = np.arange(len(starts)) - (len(starts) - 1) / 2
    ends = target + np.stack([-150.0 * np.abs(side), 150.0 * side, 0.0 * side], -1)
    f = (t / duration)[None, :, None]
    p = starts[:, None] + f * (ends - starts)[:, None]
    rpy = np.zeros_like(p)
    return {"t": t, "p": p, "v": np.gradient(p, t, axis=1), "rpy": rpy}


def _frame_ms(scenario, model, flight, *, width, height, style, show_terrain, n) -> float:
    from harness.render import SceneRenderer

    times = list(flight["t"][len(flight["t"]) // 4 :: max(1, len(flight["t"]) // (2 * n))][:n])
    samples = []
    with SceneRenderer(
        scenario, model, width=width, height=height, style=style, show_terrain=show_terrain
    ) as r:
        r.frame(flight, float(times[0]), planned=flight["p"])  # warm-up: shaders, uploads
        for t in times:
            t0 = time.perf_counter()
            r.frame(flight, float(t), planned=flight["p"])
            samples.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(samples)


def _writer_ms(scenario, model, flight, *, width, height, fps, n) -> float:
    import imageio_ffmpeg
    import numpy as np

    from harness.render import SceneRenderer
    from harness.render.video import PRESET

    with SceneRenderer(scenario, model, width=width, height=height) as r:
        frames = [
            r.frame(flight, float(t), planned=flight["p"]).copy()
            for t in np.linspace(flight["t"][0], flight["t"][-1], 8)
        ]
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        w = imageio_ffmpeg.write_frames(
            str(Path(tmp) / "bench.mp4"),
            (width, height),
            fps=fps,
            codec="libx264",
            quality=6.0,
            macro_block_size=2,
            ffmpeg_log_level="error",
            output_params=["-preset", PRESET],
        )
        w.send(None)
        for k in range(n):
            w.send(frames[k % len(frames)])
        w.close()
        return 1e3 * (time.perf_counter() - t0) / n


def _video_cost(
    scenario, model, flight, *, seconds: tuple[float, float], **kwargs
) -> tuple[float, float]:
    """End to end, ``render_video`` (render and encoder sharing the CPU) of two lengths:
    (s of fixed cost: model, renderer, camera track; ms per frame), from the difference."""
    from harness.render.video import DEFAULT_FPS, render_video

    fps = kwargs.get("fps", DEFAULT_FPS)
    walls = []
    with tempfile.TemporaryDirectory() as tmp:
        for s in seconds:
            t0 = time.perf_counter()
            render_video(
                scenario, flight, flight, Path(tmp) / "bench.mp4", seconds=s, model=model, **kwargs
            )
            walls.append(time.perf_counter() - t0)
    frames = [round(s * fps) for s in seconds]
    per_frame = (walls[1] - walls[0]) / (frames[1] - frames[0])
    return walls[0] - frames[0] * per_frame, 1e3 * per_frame


def measure(
    quick: bool = False,
    *,
    width: int | None = None,
    height: int | None = None,
    fps: int | None = None,
) -> dict[str, Any]:
    """ms per frame with and without terrain, writer ms per frame, and the video estimate, at
    the video's default size and rate (or the ones given)."""
    from harness.inputs import load_scenario
    from harness.render import RenderStyle
    from harness.render.video import DEFAULT_FPS, DEFAULT_HEIGHT, DEFAULT_WIDTH
    from mjcf.scene import build_model

    scenario = load_scenario(SCENARIO)
    flight = straight_formation(scenario)
    n = 6 if quick else 30
    size = {"width": width or DEFAULT_WIDTH, "height": height or DEFAULT_HEIGHT}
    fps = fps or DEFAULT_FPS
    out: dict[str, Any] = {**size, "fps": fps, "frames": n}
    model = build_model(scenario)
    out["hfield"] = (
        [int(model.hfield_nrow[0]), int(model.hfield_ncol[0])] if model.nhfield else None
    )
    out["frame_ms_terrain"] = _frame_ms(
        scenario, model, flight, style=RenderStyle(), show_terrain=True, n=n, **size
    )
    out["frame_ms_no_terrain"] = _frame_ms(
        scenario, model, flight, style=RenderStyle(), show_terrain=False, n=n, **size
    )
    if not quick:
        out["frame_ms_terrain_msaa4"] = _frame_ms(
            scenario, model, flight, style=RenderStyle(samples=4), show_terrain=True, n=n, **size
        )
    out["writer_ms"] = _writer_ms(scenario, model, flight, fps=fps, n=4 * n, **size)
    setup, per_frame = _video_cost(
        scenario, model, flight, seconds=(0.5, 2.0) if quick else (1.0, 5.0), fps=fps, **size
    )
    out["video_setup_s"], out["video_ms_per_frame"] = setup, per_frame
    out["video_s_1000s_mission"] = setup + per_frame * 60.0 * fps / 1e3
    out["cpu_count"] = os.cpu_count()
    out["load_average"] = os.getloadavg()[0]
    return {k: round(v, 2) if isinstance(v, float) else v for k, v in out.items()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer frames, no MSAA comparison")
    ap.add_argument(
        "--size", default=None, help="WxH instead of the video's default, e.g. 1280x720"
    )
    ap.add_argument("--fps", type=int, default=None, help="instead of the video's default")
    args = ap.parse_args(argv)
    w, h = (int(v) for v in args.size.split("x")) if args.size else (None, None)
    json.dump(measure(quick=args.quick, width=w, height=h, fps=args.fps), sys.stdout, indent=2)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

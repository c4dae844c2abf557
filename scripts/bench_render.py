"""Cost of the offscreen renders and of the video, on the complex scenario's real scene.

In one process, side by side: ms per frame of ``SceneRenderer.frame`` at the video's default
size for four renderers open together and taking turns frame by frame: the renderer before
the video's decimation (the full 221 x 181 terrain, paths at even strides), the full terrain with simplified
paths, the terrain decimated for the video's nearest camera distance (the default) and no
terrain (the heightfield hidden); the H.264 writer's cost per frame (fed frames already
rendered); and ``render_video`` end to end, the default against the reference (full terrain,
even strides; the same encoder) and against itself with the encoder fed from a thread of
its own, from two lengths of video (render and
encoder share the CPU), alternated, the fastest kept. ``video_s_60s`` scales it to the default
60 s video, the same for any mission length. The UAVs fly a synthetic straight formation of
1,000 s (the render cost does not depend on the planner), with the planned paths and the flown
trails drawn as in the video. On a shared machine, run it when it is quiet.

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


def _frames_ms(setup, flight, variants, *, width, height, n) -> dict[str, float]:
    """ms a frame of ``SceneRenderer.frame`` for each variant (name -> SceneRenderer keywords),
    all renderers open together and taking turns frame by frame (so that a change of load
    hits them all): the median over n frames, and the median of the process CPU time."""
    from contextlib import ExitStack

    from harness.render import SceneRenderer

    times = list(flight["t"][len(flight["t"]) // 4 :: max(1, len(flight["t"]) // (2 * n))][:n])
    wall: dict[str, list[float]] = {name: [] for name in variants}
    cpu: dict[str, list[float]] = {name: [] for name in variants}
    with ExitStack() as stack:
        renderers = {
            name: stack.enter_context(SceneRenderer(setup, width=width, height=height, **kwargs))
            for name, kwargs in variants.items()
        }
        for r in renderers.values():
            r.frame(flight, float(times[0]), planned=flight["p"])  # warm-up: shaders, uploads
        for t in times:
            for name, r in renderers.items():
                t0, c0 = time.perf_counter(), time.process_time()
                r.frame(flight, float(t), planned=flight["p"])
                wall[name].append(time.perf_counter() - t0)
                cpu[name].append(time.process_time() - c0)
    out = {name: 1e3 * statistics.median(v) for name, v in wall.items()}
    out.update({f"{name}_cpu": 1e3 * statistics.median(v) for name, v in cpu.items()})
    return out


def _writer_ms(setup, model, flight, *, width, height, fps, n) -> float:
    import imageio_ffmpeg
    import numpy as np

    from harness.render import SceneRenderer
    from harness.render.video import PRESET

    with SceneRenderer(setup, model, width=width, height=height) as r:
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


def _video_costs(setup, flight, variants, *, seconds, repeats, **kwargs) -> dict:
    """End to end, ``render_video`` (render and encoder sharing the CPU) of two lengths for
    each variant (name -> render_video keywords), alternated ``repeats`` times, the fastest
    kept: {name: (s of fixed cost: model, renderer, camera track; ms per frame)}."""
    from harness.render.video import DEFAULT_FPS, render_video

    fps = kwargs.get("fps", DEFAULT_FPS)
    walls: dict = {name: {s: [] for s in seconds} for name in variants}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeats):
            for name, extra in variants.items():
                for s in seconds:
                    t0 = time.perf_counter()
                    render_video(
                        setup, flight, flight, Path(tmp) / "v.mp4", seconds=s, **extra, **kwargs
                    )
                    walls[name][s].append(time.perf_counter() - t0)
    frames = [round(s * fps) for s in seconds]
    out = {}
    for name, by_len in walls.items():
        w0, w1 = (min(by_len[s]) for s in seconds)
        per_frame = (w1 - w0) / (frames[1] - frames[0])
        out[name] = (w0 - frames[0] * per_frame, 1e3 * per_frame)
    return out


def nearest_distance(setup, flight, *, width: int, height: int, fps: int) -> float:
    """m: the nearest follow-camera distance of the default 60 s video of ``flight``, the one
    ``render_video`` decimates the terrain for."""
    import numpy as np

    from harness.render.camera import camera_track
    from harness.render.terrain import scene_fovy
    from harness.render.video import SMOOTH_VIDEO_S

    t = flight["t"]
    times = np.linspace(t[0], t[-1], 60 * fps)
    poses = camera_track(
        flight,
        times,
        setup,
        smooth_s=SMOOTH_VIDEO_S * (t[-1] - t[0]) / 60.0,
        fovy=scene_fovy(),
        aspect=width / height,
    )
    return min(p.distance for p in poses)


def measure(
    quick: bool = False,
    *,
    width: int | None = None,
    height: int | None = None,
    fps: int | None = None,
) -> dict[str, Any]:
    """ms per frame over the full, the decimated and no terrain, the renderer before this
    issue (full terrain, even-stride paths), the writer's ms per frame, and the video end to
    end against that reference, at the video's default size and rate (or the ones given)."""
    from harness.render.video import DEFAULT_FPS, DEFAULT_HEIGHT, DEFAULT_WIDTH
    from harness.setup import load_setup

    setup = load_setup(SCENARIO)
    flight = straight_formation(setup.scenario)
    n = 12 if quick else 40
    size = {"width": width or DEFAULT_WIDTH, "height": height or DEFAULT_HEIGHT}
    fps = fps or DEFAULT_FPS
    out: dict[str, Any] = {**size, "fps": fps, "frames": n, "uavs": len(setup.scenario.uav)}
    full, distance = scene_rows(out, setup, flight, fps=fps, size=size)
    out.update(frame_rows(setup, flight, full, distance, n=n, size=size))
    out["writer_ms"] = _writer_ms(setup, full, flight, fps=fps, n=4 * n, **size)
    cores = video_rows(out, setup, flight, full, quick=quick, fps=fps, size=size)
    out["cpu_count"] = os.cpu_count()
    out["load_average"] = os.getloadavg()[0]
    out = {k: round(v, 3) if isinstance(v, float) else v for k, v in out.items()}
    px = f"{size['width']}x{size['height']}"
    ctx = {"uavs": out["uavs"], "worlds": 1}
    out["table"] = frame_table(out, px, ctx) + video_table(out, px, ctx, cores)
    return out


def scene_rows(out: dict[str, Any], setup, flight, *, fps: int, size: dict) -> tuple[Any, float]:
    """The scene's full model and the video's nearest camera distance; into ``out`` that
    distance, the full heightfield's size and its decimation for that distance."""
    from harness.render import RenderStyle
    from harness.render.terrain import render_model
    from mjcf.scene import build_model

    full = build_model(setup.scenario, setup.world)
    distance = nearest_distance(setup, flight, fps=fps, **size)
    _, dec = render_model(
        setup, distance=distance, height=size["height"], terrain_px=RenderStyle().terrain_px
    )
    out["nearest_camera_m"] = distance
    out["hfield"] = [int(full.hfield_nrow[0]), int(full.hfield_ncol[0])] if full.nhfield else None
    if dec is not None:
        out["hfield_decimated"] = list(dec.surface.z.shape)
        out["terrain_stride"], out["terrain_error_m"] = dec.stride, dec.error
        out["terrain_bound_m"] = dec.bound
    return full, distance


def frame_rows(setup, flight, full, distance: float, *, n: int, size: dict) -> dict[str, float]:
    """ms a frame of each renderer variant (``_frames_ms``)."""
    from harness.render import RenderStyle
    from harness.render.style import VIDEO_STYLE

    old_style = RenderStyle(sky="skybox", body_min_px=0.0)
    return _frames_ms(
        setup,
        flight,
        {
            # the renderer before the decimation: the full grid, even-stride paths
            "frame_ms_reference": {"model": full},
            "frame_ms_terrain_full": {"model": full, "terrain_distance": distance},
            "frame_ms_terrain": {"terrain_distance": distance},
            "frame_ms_no_terrain": {"terrain_distance": distance, "show_terrain": False},
            # the default but for MuJoCo's skybox and the UAV bodies drawn (harness.render.sky)
            "frame_ms_skybox": {"terrain_distance": distance, "style": old_style},
            # the video's frame: the terrain one flat colour (RenderStyle.terrain_texture)
            "frame_ms_video": {"terrain_distance": distance, "style": VIDEO_STYLE},
        },
        n=n,
        **size,
    )


def video_rows(
    out: dict[str, Any], setup, flight, full, *, quick: bool, fps: int, size: dict
) -> int:
    """The video end to end of each variant (``_video_costs``) into ``out``; the cores."""
    from harness.render.segments import available_cores

    cores = available_cores()
    variants = {
        "reference": {"model": full, "threaded": False, "workers": 1},
        "default": {"workers": 1},  # one process: the renderer's own cost
        "threaded": {"threaded": True, "workers": 1},  # the encoder fed from its own thread
        "workers": {"workers": max(2, min(cores, 4))},  # harness.render.segments
    }
    costs = _video_costs(
        setup,
        flight,
        variants,
        seconds=(0.5, 2.0) if quick else (1.0, 4.0),
        repeats=2 if quick else 3,
        fps=fps,
        **size,
    )
    (ref_setup, ref_frame), (start, per_frame) = costs["reference"], costs["default"]
    out["video_setup_s"], out["video_ms_per_frame"] = start, per_frame
    out["video_reference_ms_per_frame"] = ref_frame
    out["video_threaded_ms_per_frame"] = costs["threaded"][1]
    out["video_workers"] = variants["workers"]["workers"]
    out["video_workers_setup_s"], out["video_workers_ms_per_frame"] = costs["workers"]
    out["video_workers_s_60s"] = (
        out["video_workers_setup_s"] + out["video_workers_ms_per_frame"] * 60.0 * fps / 1e3
    )
    out["video_s_60s"] = start + per_frame * 60.0 * fps / 1e3
    out["video_reference_s_60s"] = ref_setup + ref_frame * 60.0 * fps / 1e3
    return cores


def frame_table(out: dict[str, Any], px: str, ctx: dict) -> list[dict]:
    """The performance table's rows of one frame."""
    from harness.bench import row

    return [
        row(
            f"one {px} frame, complex scene, terrain decimated against none (llvmpipe)",
            f"{out['frame_ms_terrain']:.1f} ms against {out['frame_ms_no_terrain']:.1f} ms",
            out["frame_ms_terrain"] / out["frame_ms_no_terrain"],
            **ctx,
        ),
        row(
            f"one {px} frame, full {out['hfield']} terrain against none",
            f"{out['frame_ms_terrain_full']:.1f} ms against {out['frame_ms_no_terrain']:.1f} ms",
            out["frame_ms_terrain_full"] / out["frame_ms_no_terrain"],
            **ctx,
        ),
    ]


def video_table(out: dict[str, Any], px: str, ctx: dict, cores: int) -> list[dict]:
    """The performance table's rows of the video end to end and of the frame's style."""
    from harness.bench import row

    return [
        row(
            "the video end to end, this renderer against the one before (full terrain, "
            "even-stride paths; the same encoder)",
            f"{out['video_ms_per_frame']:.1f} ms a frame against "
            f"{out['video_reference_ms_per_frame']:.1f} ms; a 60 s video in "
            f"{out['video_s_60s']:.0f} s",
            out["video_ms_per_frame"] / out["video_reference_ms_per_frame"],
            **ctx,
        ),
        row(
            "the video end to end, the encoder fed from its own thread against from the render "
            "thread (the default)",
            f"{out['video_threaded_ms_per_frame']:.1f} ms a frame against "
            f"{out['video_ms_per_frame']:.1f} ms",
            out["video_threaded_ms_per_frame"] / out["video_ms_per_frame"],
            **ctx,
        ),
        *style_table(out, px, ctx),
        row(
            f"the video end to end, {out['video_workers']} worker processes against one "
            f"({cores} cores; harness.render.segments)",
            f"{out['video_workers_ms_per_frame']:.1f} ms a frame + "
            f"{out['video_workers_setup_s']:.1f} s to start against "
            f"{out['video_ms_per_frame']:.1f} ms + {out['video_setup_s']:.1f} s; a 60 s video in "
            f"{out['video_workers_s_60s']:.0f} s against {out['video_s_60s']:.0f} s",
            out["video_workers_s_60s"] / out["video_s_60s"],
            **ctx,
        ),
    ]


def style_table(out: dict[str, Any], px: str, ctx: dict) -> list[dict]:
    """The performance table's rows of the frame's sky and terrain styles."""
    from harness.bench import row

    return [
        row(
            f"one {px} frame, the flat sky and sub-pixel UAV bodies hidden against MuJoCo's "
            "skybox and every body drawn (harness.render.sky)",
            f"{out['frame_ms_terrain']:.1f} ms against {out['frame_ms_skybox']:.1f} ms "
            f"({out['frame_ms_terrain_cpu']:.1f} against {out['frame_ms_skybox_cpu']:.1f} ms CPU)",
            out["frame_ms_terrain"] / out["frame_ms_skybox"],
            **ctx,
        ),
        row(
            f"one {px} frame, the video's flat terrain against the checker texture",
            f"{out['frame_ms_video']:.1f} ms against {out['frame_ms_terrain']:.1f} ms "
            f"({out['frame_ms_video_cpu']:.1f} against {out['frame_ms_terrain_cpu']:.1f} ms CPU)",
            out["frame_ms_video"] / out["frame_ms_terrain"],
            **ctx,
        ),
    ]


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

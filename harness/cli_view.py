"""``uavform view RUN [--at T]``: replay a finished run in MuJoCo's interactive viewer."""

from __future__ import annotations

import argparse
from pathlib import Path

from .cli_guard import count, finite_float, positive_float

EXAMPLE = """examples:
  uavform view runs/small                  # play from the start, 10x real time
  uavform view runs/small --at 120 --speed 2
  uavform view runs/small --frames 300 --screenshot shot.png   # headless check (Xvfb)

keys: space play/pause, up/down speed x2 or /2, right/left 10 s forward/back,
      page up/down follow the next/previous UAV (then the free camera).
Needs a display (a desktop, or Xvfb with DISPLAY set and MUJOCO_GL=glfw)."""

AT_MAX = 1.0e6  # s: no mission is longer (contract.ranges: a duration is at most 1e6 s)
SPEED_MAX = 1.0e6  # mission seconds a second: the longest mission in one second
FRAMES_MAX = 10**9  # frames of one replay


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "view",
        help="replay a finished run in MuJoCo's interactive viewer",
        description="Replay a finished run: trails, targets, play/pause, speed, follow cameras.",
        epilog=EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("dir", type=Path, metavar="RUN", help="a finished run folder")
    p.add_argument(
        "--at",
        type=finite_float(0.0, AT_MAX, " s"),
        default=0.0,
        metavar="T",
        help="s, open at this time",
    )
    p.add_argument(
        "--speed",
        type=positive_float(SPEED_MAX),
        default=10.0,
        help="mission s per second (default 10)",
    )
    p.add_argument(
        "--frames", type=count(1, FRAMES_MAX), default=None, help="stop after this many frames"
    )
    p.add_argument("--screenshot", type=Path, default=None, help="save the last frame (PNG)")
    return p


def run(args, bars) -> int:
    import os

    from contract.errors import ScenarioError

    from .run_folder import RunFolder

    # --at, --speed and --frames are finite and in range already (argparse: cli_guard's types)
    if args.screenshot is not None and args.screenshot.suffix.lower() != ".png":
        raise ScenarioError(f"{str(args.screenshot)!r}: must be a .png file", key="--screenshot")
    run_files = RunFolder(args.dir).read(metrics=False, airframe=True)
    t_end = float(run_files.flight.t[-1])
    if not 0.0 <= args.at <= t_end:
        raise ScenarioError(f"{args.at:g} s is outside the flight (0 to {t_end:.1f} s)", key="--at")
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise ScenarioError(
            "no display: the viewer needs a desktop, or Xvfb (Xvfb :99 & then DISPLAY=:99 "
            "MUJOCO_GL=glfw uavform view ...)",
            key="view",
        )
    from .viewer import replay

    bars.close()
    shown = replay(
        run_files, at=args.at, speed=args.speed, frames=args.frames, screenshot=args.screenshot
    )
    print(f"view: {shown} frames" + (f", wrote {args.screenshot}" if args.screenshot else ""))
    return 0

"""harness.render.segments: a video rendered by worker processes has every frame, in order, as
one process renders it; a failing worker is reported and leaves nothing behind."""

from __future__ import annotations

import os
from pathlib import Path
from types import SimpleNamespace

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pytest

from harness.render.segments import render_segments
from harness.render.video import MAX_WORKERS, MIN_BLOCK, default_workers, render_video

ROOT = Path(__file__).parents[1]


def _straight(scenario, duration: float = 120.0, dt: float = 0.5) -> SimpleNamespace:
    """Every UAV from its start toward the target, in a straight line."""
    t = np.arange(0.0, duration + dt / 2, dt)
    starts = np.array([u.start for u in scenario.uav], float) + [0.0, 0.0, 30.0]
    step = np.asarray(scenario.target.position, float) - starts[0]
    p = starts[:, None] + (t / duration)[None, :, None] * 0.5 * step
    v = np.gradient(p, t, axis=1)
    return SimpleNamespace(t=t, p=p, v=v, rpy=np.zeros_like(p), names=scenario.names)


@pytest.fixture(scope="module")
def small():
    pytest.importorskip("terrain.world")
    from harness.setup import load_setup

    setup = load_setup(ROOT / "scenarios" / "small.toml")
    return setup, _straight(setup.scenario)


def _frames(path: Path) -> np.ndarray:
    import imageio.v3 as iio

    return np.stack(list(iio.imiter(path))).astype(float)


@pytest.mark.render
def test_two_workers_give_the_frames_of_one_process(small, tmp_path):
    setup, flight = small
    kw = {"seconds": 2.0, "fps": 12, "width": 320, "height": 180}
    seen: list[float] = []
    one = render_video(setup, flight, flight, tmp_path / "one.mp4", workers=1, **kw)
    two = render_video(
        setup, flight, flight, tmp_path / "two.mp4", workers=2, progress=seen.append, **kw
    )
    a, b = _frames(one), _frames(two)
    assert a.shape == b.shape == (24, 180, 320, 3)
    per_frame = np.abs(a - b).mean(axis=(1, 2, 3))  # H.264 of two segments, not one stream
    assert per_frame.max() < 2.0, per_frame
    # in order: each frame is nearer its own twin than the next frame of the other video
    assert all(np.abs(a[j] - b[j]).mean() < np.abs(a[j] - b[j + 1]).mean() for j in range(23))
    assert seen and seen[-1] == 1.0 and seen == sorted(seen)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["one.mp4", "two.mp4"]


@pytest.mark.render
def test_a_failing_worker_is_reported_and_leaves_nothing(small, tmp_path):
    job = {"setup": None, "times": np.zeros(8)}  # the worker fails on it at once
    with pytest.raises(RuntimeError, match=r"video frames (0-3|4-7): KeyError: .plan."):
        render_segments(job, tmp_path / "v.mp4", 8, 2)
    assert list(tmp_path.iterdir()) == []


def test_the_default_workers_follow_the_frames_and_the_cores():
    from harness.render.segments import available_cores

    assert default_workers(MIN_BLOCK - 1) == 1
    assert default_workers(10**6) == max(1, min(available_cores(), MAX_WORKERS))


@pytest.mark.render
def test_a_signal_during_the_workers_leaves_nothing(small, tmp_path):
    import pickle
    import signal
    import subprocess
    import sys
    import time

    setup, flight = small
    (tmp_path / "in.pickle").write_bytes(pickle.dumps((setup, flight)))
    code = (
        "import pickle, sys; from pathlib import Path\n"
        "from harness.cli_guard import signals_as_interrupts\n"
        "from harness.render.video import render_video\n"
        "s, f = pickle.loads(Path(sys.argv[1]).read_bytes())\n"
        "with signals_as_interrupts():\n"
        "    try:\n"
        "        render_video(s, f, f, sys.argv[2], seconds=30, fps=12, width=320, height=180,"
        " workers=2)\n"
        "    except KeyboardInterrupt:\n"
        "        sys.exit(143)\n"
    )
    out = tmp_path / "out"
    out.mkdir()
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": "egl"}
    proc = subprocess.Popen(
        [sys.executable, "-c", code, str(tmp_path / "in.pickle"), str(out / "v.mp4")], env=env
    )
    deadline = time.time() + 120
    while not any(p.name.endswith(".mp4") for d in out.glob(".*parts-*") for p in d.iterdir()):
        assert proc.poll() is None and time.time() < deadline
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=60) == 143
    assert list(out.iterdir()) == []


@pytest.mark.render
def test_more_workers_than_frames_is_one_frame_a_worker(small, tmp_path):
    import imageio_ffmpeg

    setup, flight = small
    path = render_video(
        setup, flight, flight, tmp_path / "v.mp4", seconds=0.25, fps=12, width=160, height=90,
        workers=4,
    )  # fmt: skip
    assert imageio_ffmpeg.count_frames_and_secs(str(path))[0] == 3

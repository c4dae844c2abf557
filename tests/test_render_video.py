"""harness.render.video: a short MP4 is whole, readable, of the asked length, and atomic."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import imageio.v3 as iio
import numpy as np
import pytest
from test_render_synthetic import make_flight, make_model, make_plan, make_setup

from harness.render import render_video


@pytest.fixture(scope="module")
def run():
    setup = make_setup()
    plan = make_plan(setup.scenario)
    return setup, plan, make_flight(plan), make_model(setup)


@pytest.mark.render
def test_tiny_video_has_the_expected_frames_and_no_temp_file(run, tmp_path):
    setup, plan, flight, model = run
    seen = []
    path = render_video(
        setup,
        plan,
        flight,
        tmp_path / "flight.mp4",
        seconds=2.0,
        fps=10,
        width=320,
        height=240,
        model=model,
        progress=seen.append,
    )
    assert path == tmp_path / "flight.mp4"
    frames = iio.imread(path, plugin="FFMPEG", index=None)
    assert frames.shape == (20, 240, 320, 3)
    assert frames[0].std() > 20 and frames[-1].std() > 20
    assert np.abs(frames[0].astype(int) - frames[-1]).mean() > 5  # the scene moves
    assert seen == sorted(seen) and seen[-1] == pytest.approx(1.0) and len(seen) == 20
    assert [f.name for f in tmp_path.iterdir()] == ["flight.mp4"]


@pytest.mark.render
def test_an_interrupted_video_leaves_nothing(run, tmp_path):
    setup, plan, flight, model = run

    def stop(fraction):
        if fraction > 0.5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        render_video(
            setup,
            plan,
            flight,
            tmp_path / "flight.mp4",
            seconds=1.0,
            fps=8,
            width=64,
            height=48,
            model=model,
            progress=stop,
        )
    assert list(tmp_path.iterdir()) == []


def test_bad_sizes_are_refused_before_any_work(run, tmp_path):
    setup, plan, flight, model = run
    with pytest.raises(ValueError, match="even sizes"):
        render_video(setup, plan, flight, tmp_path / "v.mp4", width=321, height=240, model=model)
    with pytest.raises(ValueError, match="seconds and fps must be positive"):
        render_video(setup, plan, flight, tmp_path / "v.mp4", seconds=0.0, model=model)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.render
def test_a_flight_without_its_plan_and_a_plan_without_a_flight(run, tmp_path):
    setup, plan, flight, model = run
    for name, p, f in (("flown.mp4", None, flight), ("planned.mp4", plan, None)):
        path = render_video(
            setup, p, f, tmp_path / name, seconds=0.5, fps=4, width=64, height=48, model=model
        )
        assert iio.imread(path, plugin="FFMPEG", index=None).shape == (2, 48, 64, 3)


@pytest.mark.render
def test_the_threaded_encoder_writes_the_same_frames_and_stops_cleanly(run, tmp_path):
    setup, plan, flight, model = run
    kw = dict(seconds=1.0, fps=8, width=96, height=64, model=model)
    a = render_video(setup, plan, flight, tmp_path / "a.mp4", threaded=False, **kw)
    b = render_video(setup, plan, flight, tmp_path / "b.mp4", threaded=True, **kw)
    fa = iio.imread(a, plugin="FFMPEG", index=None)
    fb = iio.imread(b, plugin="FFMPEG", index=None)
    assert fa.shape == fb.shape == (8, 64, 96, 3)
    np.testing.assert_array_equal(fa, fb)  # the same frames in the same order

    def stop(fraction):
        if fraction > 0.5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        render_video(setup, plan, flight, tmp_path / "c.mp4", threaded=True, progress=stop, **kw)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.mp4", "b.mp4"]

"""harness.video: a short MP4 is whole, readable, of the asked length, and atomic."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import imageio.v3 as iio
import numpy as np
import pytest
from test_render_synthetic import make_flight, make_model, make_plan, make_scenario

from harness.video import blend, legend_overlay, render_video, text_overlay


@pytest.fixture(scope="module")
def run():
    scenario = make_scenario()
    plan = make_plan(scenario)
    return scenario, plan, make_flight(plan), make_model(scenario)


def test_blend_is_alpha_compositing_clipped_to_the_image():
    img = np.full((10, 20, 3), 100, np.uint8)
    ov = np.zeros((4, 6, 4), np.uint8)
    ov[..., :3] = 200
    ov[:2, :, 3] = 255  # opaque top half, transparent bottom half
    blend(img, ov, -1, 3)  # 1 px from the right edge
    assert (img[3:5, 13:19] == 200).all() and (img[5:7, 13:19] == 100).all()
    assert (img[:, :13] == 100).all() and (img[:, 19:] == 100).all()
    blend(img, ov, 18, 8)  # half outside: clipped, no error
    assert (img[8:10, 18:20] == 200).all()


def test_overlays_hold_text():
    clock = text_overlay("t = 12.3 s", 20)
    assert clock.shape[2] == 4 and clock.shape[0] >= 20 and (clock[..., :3] == 255).any()
    legend = legend_overlay(["lead", "wingman1"], 16)
    assert legend.shape[0] > 2 * 16  # two lines
    assert (
        np.abs(legend[..., :3].astype(int) - [31, 119, 180]).sum(-1) < 3
    ).any()  # the lead's swatch


@pytest.mark.render
def test_tiny_video_has_the_expected_frames_and_no_temp_file(run, tmp_path):
    scenario, plan, flight, model = run
    seen = []
    path = render_video(
        scenario,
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
    scenario, plan, flight, model = run

    def stop(fraction):
        if fraction > 0.5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        render_video(
            scenario,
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
    scenario, plan, flight, model = run
    with pytest.raises(ValueError, match="even sizes"):
        render_video(scenario, plan, flight, tmp_path / "v.mp4", width=321, height=240, model=model)
    with pytest.raises(ValueError, match="seconds and fps must be positive"):
        render_video(scenario, plan, flight, tmp_path / "v.mp4", seconds=0.0, model=model)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.render
def test_a_flight_without_its_plan_and_a_plan_without_a_flight(run, tmp_path):
    scenario, plan, flight, model = run
    for name, p, f in (("flown.mp4", None, flight), ("planned.mp4", plan, None)):
        path = render_video(
            scenario, p, f, tmp_path / name, seconds=0.5, fps=4, width=64, height=48, model=model
        )
        assert iio.imread(path, plugin="FFMPEG", index=None).shape == (2, 48, 64, 3)

"""A frame of the complex mission's video, as ``render_video`` writes it: the scorer's rigid
slots and the drop lines where the video camera's projection puts them, the names apart, the
clock drawn. The first 120 s of the complex plan, flown, rendered at 320 x 192 (slow: the plan
and the flight take about a minute on 2 cores)."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import imageio
import numpy as np
import pytest
from test_render_overlays import _near

from flight.reference import SimplePlan
from harness import pipeline
from harness.figures import uav_color
from harness.render import SceneRenderer
from harness.render.camera import camera_track
from harness.render.marks import formation_marks, ground_under
from harness.render.terrain import scene_fovy
from harness.render.video import SMOOTH_VIDEO_S, render_video

W, H, FPS, SECONDS = 320, 192, 4, 1.0
pytestmark = [pytest.mark.slow, pytest.mark.render]


@pytest.fixture(scope="module")
def short_complex(setup_of):
    setup = setup_of("complex")
    plan = pipeline.plan(setup)
    n = 1201  # 120 s at the plan's 0.1 s
    short = SimplePlan(plan.t[:n], plan.names, plan.p[:, :n], plan.v[:, :n], plan.a[:, :n])
    return setup, short, pipeline.fly(setup, short)


def test_a_complex_frame_shows_slots_drop_lines_names_and_the_time(short_complex, tmp_path):
    setup, plan, flight = short_complex
    path = render_video(setup, plan, flight, tmp_path / "v.mp4", seconds=SECONDS, fps=FPS,
                        width=W, height=H, workers=1)  # fmt: skip
    reader = imageio.get_reader(path, "ffmpeg")
    frames = [np.asarray(f) for f in reader]
    reader.close()
    n = round(SECONDS * FPS)
    assert len(frames) == n
    t = np.asarray(flight.t, float)
    times = np.linspace(t[0], t[-1], n)
    speed = (t[-1] - t[0]) / (n / FPS)
    from harness.render.style import VIDEO_STYLE

    poses = camera_track(flight, times, setup, smooth_s=SMOOTH_VIDEO_S * speed,
                         fovy=scene_fovy(), aspect=W / H, style=VIDEO_STYLE)  # fmt: skip
    j = n - 1
    when = float(times[j])
    slots = formation_marks(setup, plan, flight).at(when)[0]
    with SceneRenderer(setup, None, width=W, height=H, style=VIDEO_STYLE) as r:
        clean = r.frame(flight, when, camera=poses[j], planned=np.asarray(plan.p), slots=slots)
        p = r.track(flight).state(when)[0]
        mid = np.column_stack([p[:, :2], 0.5 * (p[:, 2] + ground_under(setup, p))])
        slot_px, mid_px, boxes = r.project(slots), r.project(mid), r.label_boxes
    img = frames[j]
    # a slot counts only where its wingman is not on it: else the marker alone would pass
    apart = np.linalg.norm(slots - p[1:], axis=1) > 50.0
    inside = [(w, px) for w, px in enumerate(slot_px)
              if apart[w] and 3 <= px[0] < W - 3 and 3 <= px[1] < H - 3]  # fmt: skip
    assert inside, "no slot apart from its wingman in view"
    for w, px in inside:
        assert _near(img, px, uav_color(w + 1), r=3, cos=0.93), f"slot of wingman {w + 1}"
    for i, px in enumerate(mid_px):
        if 3 <= px[0] < W - 3 and 3 <= px[1] < H - 3:
            assert _near(img, px, uav_color(i), r=3, cos=0.9), f"drop line of UAV {i}"
    for a in range(len(boxes)):
        for b in range(a + 1, len(boxes)):
            (xa, ya, wa, ha), (xb, yb, wb, hb) = boxes[a], boxes[b]
            assert xa + wa <= xb or xb + wb <= xa or ya + ha <= yb or yb + hb <= ya
    # the clock at the top left: light glyphs on a dark box, where the scene alone has neither
    region = (slice(10, 23), slice(10, 110))
    dark, light = np.all(img[region] < 120, axis=-1), np.all(img[region] > 200, axis=-1)
    assert dark.mean() > 0.3 and light.sum() > 20, (dark.mean(), light.sum())
    assert np.all(clean[region] < 120, axis=-1).mean() < 0.05

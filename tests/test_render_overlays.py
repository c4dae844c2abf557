"""The video's overlays (``harness.render.marks``, ``overlays.place_labels``, ``ground``): the
slots are the scorer's, the marks are drawn where the camera's projection puts them, the names
never overlap, the clock is drawn, and the follow camera keeps the ground in frame."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pytest
from test_render_synthetic import make_checked_setup, make_flight, make_model, make_plan

from harness.figures import uav_color
from harness.render import CameraPose, SceneRenderer, blend, text_overlay
from harness.render.ground import MIN_GROUND, ground_share, grounded
from harness.render.marks import formation_marks, ground_under
from harness.render.overlays import place_labels
from harness.render.style import RenderStyle
from scoring.rigid import judge_flight

W, H = 320, 192


@pytest.fixture(scope="module")
def run():
    setup = make_checked_setup()
    plan = make_plan(setup.scenario)
    return setup, plan, make_flight(plan)


def test_marks_are_the_scorers_slots_at_any_time(run):
    setup, plan, flight = run
    marks = formation_marks(setup, plan, flight)
    j = judge_flight(setup.scenario, setup.world, plan, flight)
    k = 1234
    slots, err = marks.at(float(j.t[k]))
    np.testing.assert_allclose(slots, j.slots[:, k])
    np.testing.assert_allclose(err, j.distance[:, k])
    # halfway between two samples: the mean of the two
    mid = marks.at(0.5 * float(j.t[k] + j.t[k + 1]))[0]
    np.testing.assert_allclose(mid, 0.5 * (j.slots[:, k] + j.slots[:, k + 1]))
    # an independent oracle: the synthetic plan puts each slot at its T*_i (the climb of
    # 0.5 m/s in 10 m/s tilts the scorer's frame by at most 3 deg: 20 m at 400 m)
    tk = np.interp(float(j.t[k]), plan.t, np.arange(len(plan.t)))
    np.testing.assert_allclose(slots, plan.target[1:, round(tk)], atol=25.0)


def test_labels_never_overlap_and_stay_near_their_anchor():
    rng = np.random.default_rng(3)
    anchors = rng.uniform([100, 60], [140, 90], (6, 2))  # six names crowded in 40 x 30 px
    sizes = np.tile([60, 14], (6, 1))
    at = place_labels(anchors, sizes, 320, 200)
    boxes = np.concatenate([at, sizes], axis=1)
    for a in range(6):
        for b in range(a + 1, 6):
            (xa, ya, wa, ha), (xb, yb, wb, hb) = boxes[a], boxes[b]
            assert xa + wa <= xb or xb + wb <= xa or ya + ha <= yb or yb + hb <= ya, (a, b)
    centre = at + sizes / 2
    assert np.all(np.linalg.norm(centre - anchors, axis=1) < 120)


def test_ground_fills_the_frame_at_the_worlds_edge():
    lo, hi = (0.0, 0.0, 0.0), (3000.0, 3000.0, 1000.0)
    edge = CameraPose((2950.0, 2950.0, 300.0), 600.0, 45.0, -50.0)  # looking out of the corner
    assert ground_share(edge, 45.0, 16 / 9, lo, hi, 0.0) < 0.5
    fixed = grounded(edge, 45.0, 16 / 9, lo, hi, 0.0)
    assert ground_share(fixed, 45.0, 16 / 9, lo, hi, 0.0) >= MIN_GROUND
    # straight down from 1 km: row u (-1..1 of the 9) meets the ground at x = 1500 + u h,
    # h = 1 km tan(fovy / 2); an edge at u = 0.5 leaves 7 of the 9 rows on the ground
    down = CameraPose((1500.0, 1500.0, 0.0), 1000.0, 0.0, -90.0 + 1e-9)
    assert ground_share(down, 45.0, 1.0, lo, hi, 0.0) == 1.0
    h = 1000.0 * np.tan(np.radians(22.5))
    edge_x = (1500.0 + 0.5 * h + 1.0, 3000.0)
    assert ground_share(down, 45.0, 1.0, lo, edge_x, 0.0) == pytest.approx(7 / 9)


def _near(img: np.ndarray, px: np.ndarray, rgb, r: int = 2, cos: float = 0.97) -> bool:
    """Some pixel within r of px has the colour rgb's hue (cosine of the RGB directions)."""
    x, y = int(np.rint(px[0])), int(np.rint(px[1]))
    patch = img[max(y - r, 0) : y + r + 1, max(x - r, 0) : x + r + 1].reshape(-1, 3).astype(float)
    c = np.asarray(rgb, float)
    sim = patch @ c / (np.linalg.norm(patch, axis=1) * np.linalg.norm(c) + 1e-9)
    return bool(np.any((sim > cos) & (patch.max(axis=1) > 40)))


@pytest.mark.render
def test_slots_drop_lines_and_clock_are_drawn_where_projected(run):
    setup, plan, flight = run
    marks = formation_marks(setup, plan, flight)
    when = 5.0  # the wingmen ~230 m off their slots: slots and markers apart
    slots = marks.at(when)[0]
    style = RenderStyle(goal=False)
    with SceneRenderer(setup, make_model(setup, sep="_"), width=W, height=H, style=style) as r:
        img = r.frame(flight, when, camera="follow", flown=False, slots=slots)
        p = r.track(flight).state(when)[0]
        ground = ground_under(setup, p)
        mid = np.column_stack([p[:, :2], 0.5 * (p[:, 2] + ground)])
        for w, px in enumerate(r.project(slots)):
            assert _near(img, px, uav_color(w + 1)), f"slot of wingman {w + 1} at {px}"
        for i, px in enumerate(r.project(mid)):
            assert _near(img, px, uav_color(i), cos=0.95), f"drop line of UAV {i} at {px}"
        boxes = r.label_boxes
        assert len(boxes) == 5
        for a in range(5):
            for b in range(a + 1, 5):
                (xa, ya, wa, ha), (xb, yb, wb, hb) = boxes[a], boxes[b]
                assert xa + wa <= xb or xb + wb <= xa or ya + ha <= yb or yb + hb <= ya
    clock = text_overlay(f"t = {when:7.1f} s", 12)
    before = img.copy()
    blend(img, clock, 10, 10)
    region = (slice(10, 10 + clock.shape[0]), slice(10, 10 + clock.shape[1]))
    changed = np.any(img[region] != before[region], axis=-1)
    white = np.all(img[region] > 200, axis=-1) & ~np.all(before[region] > 200, axis=-1)
    assert changed.mean() > 0.1 and white.sum() > 30  # the glyphs, white over the scene

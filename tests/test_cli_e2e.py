"""End to end through the ``uavform`` command on the small scenario: files, exit codes 0/1/2,
numbers recomputable from the saved files, a rendered frame with content, no overwrite, and no
half-written file after an interruption."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from harness.cli import main

ROOT = Path(__file__).resolve().parents[1]
SMALL = ROOT / "scenarios" / "small.toml"
VIDEO = ["--video-seconds", "2", "--video-fps", "6", "--video-size", "320x240"]


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("e2e") / "small"
    code = main(["-q", "run", str(SMALL), "--out", str(out), *VIDEO])
    return code, out


def test_run_writes_every_file_and_its_exit_code_follows_the_bounds(small_run):
    code, out = small_run
    bounds = json.loads((out / "metrics.json").read_text())["bounds"]
    assert code == (0 if all(row["pass"] for row in bounds) else 1)
    for name in (
        "scenario.json",
        "terrain.npz",
        "plan.npz",
        "flight.npz",
        "metrics.json",
        "report.md",
        "flight.mp4",
    ):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    figures = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert len(figures) >= 6, figures
    report = (out / "report.md").read_text()
    for fig in figures:
        assert f"figures/{fig}" in report
    assert not list(out.rglob("*.part*"))


def test_saved_files_follow_the_contract(small_run):
    _, out = small_run
    plan = np.load(out / "plan.npz")
    flight = np.load(out / "flight.npz")
    terrain = np.load(out / "terrain.npz")
    u, n = plan["p"].shape[:2]
    assert plan["t"].shape == (n,) and plan["names"].shape == (u,)
    for key in ("p", "v", "a", "target"):
        assert plan[key].shape == (u, n, 3), key
    m = flight["t"].shape[0]
    for key in ("p", "v", "rpy", "ref_p"):
        assert flight[key].shape == (u, m, 3), key
    assert flight["rotor_speed"].shape == (u, m, 4)
    assert terrain["z"].shape == (terrain["y"].size, terrain["x"].size)
    scenario = json.loads((out / "scenario.json").read_text())
    assert scenario["planner"]["dt"] == pytest.approx(plan["t"][1] - plan["t"][0])
    # The logs are at the figures' rate, not the physics rate.
    assert flight["t"][1] - flight["t"][0] >= 0.05


def test_metrics_recompute_from_the_files(small_run):
    _, out = small_run
    metrics = json.loads((out / "metrics.json").read_text())
    flight = np.load(out / "flight.npz")
    err = np.linalg.norm(flight["p"] - flight["ref_p"], axis=-1)
    assert metrics["tracking_error_max"] == pytest.approx(float(err.max()), rel=1e-12)
    # The formation metrics are recomputed from the files in tests/test_recompute.py.
    length = np.linalg.norm(np.diff(flight["p"], axis=1), axis=-1).sum(axis=1)
    names = [str(n) for n in flight["names"]]
    for name, value in zip(names, length, strict=True):
        assert metrics["path_length"][name] == pytest.approx(float(value), rel=1e-9)
    rows = {r["name"]: r for r in metrics["bounds"]}
    assert rows["tracking_error_max"]["limit"] == 0.5 and rows["tracking_error_max"]["pass"]


def test_video_and_overview_have_content(small_run):
    import imageio.v3 as iio

    _, out = small_run
    frames = (
        iio.imread(out / "flight.mp4", plugin="pyav")
        if _has_pyav()
        else _frames_ffmpeg(out / "flight.mp4")
    )
    assert len(frames) == 12  # 2 s at 6 fps
    frame = np.asarray(frames[len(frames) // 2])
    assert frame.shape[:2] == (240, 320)
    # Not a blank frame: sky and terrain give at least a few hundred distinct colours, and the
    # camera keeps the ground in view (harness.render.ground): the pale-blue sky is under half
    # the frame, the terrain's green over a third of it.
    assert len(np.unique(frame.reshape(-1, 3) // 8, axis=0)) > 50
    rgb = frame.astype(int)
    sky = (rgb[..., 2] > 200) & (rgb[..., 2] > rgb[..., 0] + 15)
    green = (rgb[..., 1] > rgb[..., 0] + 8) & (rgb[..., 1] > rgb[..., 2] + 8)
    assert sky.mean() < 0.5 and green.mean() > 1 / 3, (sky.mean(), green.mean())
    overview = iio.imread(out / "figures" / "overview.png")
    assert overview.std() > 10


def _has_pyav() -> bool:
    try:
        import av  # noqa: F401
    except ImportError:
        return False
    return True


def _frames_ffmpeg(path: Path) -> list[np.ndarray]:
    import imageio

    with imageio.get_reader(path, format="FFMPEG") as reader:
        return [np.asarray(f) for f in reader]


def test_no_silent_overwrite(small_run, capsys):
    _, out = small_run
    before = {p: p.stat().st_mtime_ns for p in out.iterdir() if p.is_file()}
    assert main(["-q", "run", str(SMALL), "--out", str(out), "--no-video"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "earlier run" in err
    assert before == {p: p.stat().st_mtime_ns for p in out.iterdir() if p.is_file()}


def test_fly_a_saved_plan_with_a_failed_bound_exits_1(small_run, tmp_path, capsys):
    _, out = small_run
    tight = tmp_path / "tight.toml"
    text = SMALL.read_text().replace("tracking_error_max = 0.5", "tracking_error_max = 0.000001")
    tight.write_text(text)
    dest = tmp_path / "fly"
    code = main(["-q", "fly", str(tight), "--plan", str(out / "plan.npz"), "--out", str(dest)])
    assert code == 1
    metrics = json.loads((dest / "metrics.json").read_text())
    row = next(r for r in metrics["bounds"] if r["name"] == "tracking_error_max")
    assert not row["pass"] and row["limit"] == 0.000001
    assert "FAIL" in capsys.readouterr().out
    for name in ("scenario.json", "terrain.npz", "plan.npz", "flight.npz"):
        assert (dest / name).is_file()


def test_fly_refuses_a_plan_of_other_uavs(small_run, tmp_path, capsys):
    _, out = small_run
    assert (
        main(
            [
                "-q",
                "fly",
                str(ROOT / "scenarios" / "simple.toml"),
                "--plan",
                str(out / "plan.npz"),
                "--out",
                str(tmp_path / "x"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "--plan" in err and "UAVs" in err
    assert not (tmp_path / "x").exists()


def test_render_redoes_figures(small_run, tmp_path):
    _, out = small_run
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    for png in (copy / "figures").glob("*.png"):
        png.unlink()
    (copy / "report.md").unlink()
    assert main(["-q", "render", str(copy), "--no-video"]) == 0
    assert len(list((copy / "figures").glob("*.png"))) >= 6
    assert (copy / "report.md").is_file()
    assert main(["-q", "render", str(tmp_path / "nothing-here")]) == 2


def test_interrupted_run_leaves_no_half_written_file(tmp_path, monkeypatch):
    import flight.loop as flight_module

    def interrupted(*args, **kwargs):
        progress = kwargs.get("progress")
        if progress:
            progress(0.5)
        raise KeyboardInterrupt

    monkeypatch.setattr(flight_module, "fly", interrupted)
    out = tmp_path / "cut"
    assert main(["-q", "run", str(SMALL), "--out", str(out), "--no-video"]) == 130
    names = sorted(p.name for p in out.iterdir())
    # finished files only, and the marker that says the run was interrupted
    assert names == ["interrupted.json", "plan.npz", "scenario.json", "terrain.npz"]
    np.load(out / "plan.npz")["p"]  # complete and readable


def test_report_links_resolve_from_a_relative_run_folder(small_run, tmp_path, monkeypatch):
    """The default ``--out`` is relative (runs/<name>-<time>): links must still be figures/..."""
    _, out = small_run
    copy = tmp_path / "rel"
    shutil.copytree(out, copy)
    monkeypatch.chdir(tmp_path)
    assert main(["-q", "render", "rel", "--no-video"]) == 0
    text = (copy / "report.md").read_text()
    links = [line.split("](")[1].rstrip(")") for line in text.splitlines() if line.startswith("![")]
    assert links and all(link.startswith("figures/") and (copy / link).is_file() for link in links)

"""An interrupted run says so: one line naming the signal and the stage, exit 128 + the signal,
``interrupted.json`` in the run folder listing what is missing, a note in an earlier report, and
``uavform render`` finishing a run stopped in its outputs.

The end-to-end cases stop a real ``uavform`` process at a fixed stage through the test hook
``UAVFORM_TEST_SIGNAL_AT=STAGE[:SIGNAME]`` (``harness.pipeline``): the process sends itself the
signal as that stage starts.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from contract.errors import ScenarioError
from harness.cli import main
from harness.cli_guard import Terminated, interrupt_exit, signals_as_interrupts
from harness.pipeline import TEST_SIGNAL, marking, output_stages, stage
from harness.run_folder import RunFolder

ROOT = Path(__file__).resolve().parents[1]
SMALL = ROOT / "scenarios" / "small.toml"
VIDEO = ["--video-seconds", "2", "--video-fps", "6", "--video-size", "320x240"]


def test_the_interrupt_lines():
    err = KeyboardInterrupt()
    err.stage = "setup"
    assert interrupt_exit(err) == (
        130,
        "uavform: interrupted (SIGINT) during setup; nothing was written, no partial file was left",
    )
    err = Terminated(signal.SIGHUP)
    err.stage, err.folder, err.missing, err.renderable = "video", Path("r"), ["flight.mp4"], True
    assert interrupt_exit(err) == (
        129,
        "uavform: interrupted (SIGHUP) during video; r keeps the finished files; missing: "
        "flight.mp4 (interrupted.json); uavform render r finishes it",
    )
    err.missing, err.renderable = [], False
    assert interrupt_exit(err)[1] == (
        "uavform: interrupted (SIGHUP) during video; r: no file is missing (interrupted.json)"
    )
    assert interrupt_exit(Terminated(signal.SIGTERM)) == (
        143,
        "uavform: interrupted (SIGTERM); finished files are kept, no partial file was left",
    )


def _finished(path: Path) -> RunFolder:
    """A folder holding a run's files (placeholders) and an earlier report."""
    path.mkdir()
    for name in RunFolder.RUN_FILES:
        (path / name).write_text("x")
    (path / RunFolder.FIGURES).mkdir()
    (path / RunFolder.REPORT).write_text("# the earlier report\n")
    return RunFolder(path)


def test_a_marker_is_written_noted_and_settled(tmp_path):
    folder = _finished(tmp_path / "run")
    with pytest.raises(Terminated), marking(folder, output_stages(True)):
        with stage("figures"):
            pass
        with stage("video"):
            raise Terminated(signal.SIGTERM)
    marker = folder.interruption()
    assert marker["signal"] == "SIGTERM" and marker["stage"] == "video"
    assert marker["missing"] == ["flight.mp4"]  # report.md is the earlier one, whole
    report = (folder / folder.REPORT).read_text()
    assert report.startswith("# the earlier report\n\n## Interrupted\n\nThis run was stopped by ")
    assert report.count("## Interrupted") == 1 and f"uavform render {folder.path}" in report
    with marking(folder, output_stages(False)):  # render --no-video: the video still missing
        (folder / folder.REPORT).write_text("# the new report\n")
    assert folder.interruption()["missing"] == ["flight.mp4"]
    assert (folder / folder.REPORT).read_text().count("## Interrupted") == 1
    with marking(folder, output_stages(True)):
        (folder / folder.VIDEO).write_bytes(b"mp4")
        (folder / folder.REPORT).write_text("# the last report\n")
    assert folder.interruption() is None and not folder.has(folder.INTERRUPTED)
    assert (folder / folder.REPORT).read_text() == "# the last report\n"


def test_a_stage_folder_counts_missing_and_between_stages_the_next_is_named(tmp_path):
    folder = _finished(tmp_path / "run")
    with pytest.raises(KeyboardInterrupt) as stopped, marking(folder, ("figures", "report")):
        with stage("figures"):
            raise KeyboardInterrupt  # Ctrl-C: figures/ exists but is not whole
    assert (stopped.value.stage, stopped.value.missing) == ("figures", ["figures"])
    (folder / folder.METRICS).unlink()
    with pytest.raises(KeyboardInterrupt) as stopped, marking(folder, ("fly", "score")):
        raise KeyboardInterrupt  # in no stage: the first whose files are missing
    assert (stopped.value.stage, stopped.value.missing) == ("score", ["metrics.json"])
    assert stopped.value.renderable is False
    with pytest.raises(ScenarioError, match=r"missing metrics\.json; stopped by SIGINT during "
                       r"score \(interrupted\.json\)\)$"):  # fmt: skip
        folder.read()


def test_the_test_hook_sends_its_signal_as_the_stage_starts(monkeypatch):
    monkeypatch.setenv(TEST_SIGNAL, "views:SIGHUP")
    with pytest.raises(Terminated) as stopped, signals_as_interrupts():
        with stage("figures"):
            pass
        with stage("views"):
            pytest.fail("the stage ran on")
    assert (stopped.value.signum, stopped.value.stage) == (signal.SIGHUP, "views")


def _uavform(tmp_path: Path, at: str, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": "egl", TEST_SIGNAL: at}
    return subprocess.run(
        [sys.executable, "-m", "harness.cli", "-q", *args],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip


def test_a_run_stopped_in_its_setup_writes_nothing(tmp_path):
    out = tmp_path / "out"
    done = _uavform(tmp_path, "setup:SIGHUP", "run", str(SMALL), "--out", str(out))
    assert done.returncode == 129
    assert done.stderr == (
        "uavform: interrupted (SIGHUP) during setup; nothing was written, no partial file was "
        "left\n"
    )
    assert list(tmp_path.iterdir()) == []


def test_a_plan_stopped_by_ctrl_c_says_so(tmp_path):
    out = tmp_path / "out"
    done = _uavform(tmp_path, "plan:SIGINT", "plan", str(SMALL), "--out", str(out))
    assert done.returncode == 130
    assert done.stderr == (
        f"uavform: interrupted (SIGINT) during plan; {out} keeps the finished files; missing: "
        "plan.npz (interrupted.json)\n"
    )
    marker = json.loads((out / "interrupted.json").read_text())
    assert (marker["signal"], marker["stage"], marker["missing"]) == (
        "SIGINT",
        "plan",
        ["plan.npz"],
    )
    assert sorted(p.name for p in out.iterdir()) == [
        "interrupted.json",
        "scenario.json",
        "terrain.npz",
    ]


@pytest.mark.render
def test_a_run_stopped_in_its_video_says_so_and_render_finishes_it(tmp_path, capsys):
    out = tmp_path / "run"
    done = _uavform(tmp_path, "video", "run", str(SMALL), "--out", str(out), *VIDEO)
    assert done.returncode == 143
    assert done.stderr == (
        f"uavform: interrupted (SIGTERM) during video; {out} keeps the finished files; missing: "
        f"flight.mp4, report.md (interrupted.json); uavform render {out} finishes it\n"
    )
    marker = json.loads((out / "interrupted.json").read_text())
    assert (marker["signal"], marker["stage"]) == ("SIGTERM", "video")
    assert marker["missing"] == ["flight.mp4", "report.md"] and marker["time"].endswith("+00:00")
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == sorted(
        [*RunFolder.RUN_FILES, "figures", "interrupted.json"]
    )
    assert main(["-q", "render", str(out), *VIDEO]) == 0
    assert capsys.readouterr().out == (
        f"wrote figures and report in {out}; the interrupted run is finished\n"
    )
    assert not (out / "interrupted.json").exists()
    report = (out / "report.md").read_text()
    assert (out / "flight.mp4").stat().st_size > 0
    assert "## Video" in report and "## Interrupted" not in report

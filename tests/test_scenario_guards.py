"""Guards around the scenario: safe run-folder names, atomic claims, the plan's digest, the caps,
signals (SIGTERM and SIGHUP like Ctrl-C), and MuJoCo's log kept out of the user's folder."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from contract.caps import check_costs, estimate
from contract.digest import check_plan_matches, plan_digest
from contract.errors import ScenarioError
from contract.scenario import scenario_to_dict
from harness.campaign.runner import run_scenario
from harness.run_folder import NAME_MAX, RunDirError, RunFolder, folder_name
from harness.setup import load_scenario, scenario_from_dict

ROOT = Path(__file__).resolve().parents[1]
SMALL = ROOT / "scenarios" / "small.toml"


@pytest.mark.parametrize(
    "name, folder",
    [
        ("simple", "simple"),
        ("../../escape", "escape"),
        ("/etc/passwd", "etc-passwd"),
        (".", "scenario"),
        ("..", "scenario"),
        (".hidden", "hidden"),
        ("a\nb", "a-b"),
        ("x" * 200, "x" * NAME_MAX),
        ("vol de nuit: été", "vol-de-nuit-t"),
    ],
)
def test_folder_names_are_one_safe_component(name, folder):
    assert folder_name(name) == folder


def test_fresh_run_dirs_stay_inside_runs(tmp_path):
    root = tmp_path / "runs"
    for name in ("../../up", "/abs/path", "..", "a/b/c"):
        out = RunFolder.fresh(name, root).path
        assert out.parent == root and out.is_dir()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs"]


def test_an_empty_out_is_claimed_once(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    assert RunFolder.claim(out, ["plan.npz"], whole=True).path == out
    assert (out / RunFolder.CLAIM).is_dir()
    with pytest.raises(RunDirError, match="earlier run"):  # the second claimant loses
        RunFolder.claim(out, ["plan.npz"], whole=True)
    fresh = tmp_path / "new"
    assert RunFolder.claim(fresh, [], whole=True).path == fresh and list(fresh.iterdir()) == []


def test_two_runs_on_one_out_cannot_both_claim_it(tmp_path):
    """Many processes claim one empty folder at the same moment: exactly one wins."""
    out = tmp_path / "out"
    out.mkdir()
    code = (
        "import sys, time; from harness.run_folder import RunFolder, RunDirError\n"
        f"time.sleep(max(0.0, {time.time() + 1.5!r} - time.time()))\n"
        "try:\n    RunFolder.claim(sys.argv[1], [], whole=True).path; print('won')\n"
        "except RunDirError:\n    print('lost')\n"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    procs = [
        subprocess.Popen([sys.executable, "-c", code, str(out)], stdout=subprocess.PIPE, env=env)
        for _ in range(4)
    ]
    results = sorted(p.communicate(timeout=60)[0].decode().strip() for p in procs)
    assert results == ["lost", "lost", "lost", "won"]


def test_the_digest_covers_the_planning_inputs_only(tmp_path):
    s = load_scenario(SMALL)
    digest = plan_digest(s)
    assert plan_digest(load_scenario(SMALL)) == digest  # reproducible
    flown_differently = s.replace(
        flight=s.flight.__class__(physics_dt=0.001), bounds=s.bounds.__class__()
    )
    check_plan_matches(digest, flown_differently, "p.npz")  # flight and bounds are not inputs
    check_plan_matches(digest, run_scenario(s, 3), "p.npz")  # nor a campaign run's draws
    check_plan_matches(None, s, "p.npz")  # a plan that records nothing is not judged here
    data = scenario_to_dict(s)
    data["limits"]["separation"] = 25.0
    data["seed"] = s.seed + 1  # flat terrain: the seed is no planning input
    other = scenario_from_dict(data, base_dir=str(SMALL.parent))
    with pytest.raises(ScenarioError, match=r"its \[limits\] differs"):
        check_plan_matches(digest, other, "p.npz")
    with pytest.raises(ScenarioError, match="unreadable"):
        check_plan_matches("{not json", s, "p.npz")


def test_a_dem_is_digested_by_its_content(tmp_path):
    import numpy as np

    text = (
        (ROOT / "tests" / "test_hostile.py")
        .read_text()
        .split('BASE = textwrap.dedent(\n    """')[1]
    )
    text = text.split('"""')[0].replace('kind = "flat"', 'kind = "file"\npath = "dem.npy"')
    (tmp_path / "s.toml").write_text(text)
    np.save(tmp_path / "dem.npy", np.zeros((9, 9)))
    a = plan_digest(load_scenario(tmp_path / "s.toml"))
    np.save(tmp_path / "dem.npy", np.full((9, 9), 5.0))
    with pytest.raises(ScenarioError, match=r"its \[terrain\] differs"):
        check_plan_matches(a, load_scenario(tmp_path / "s.toml"), "p.npz")


def test_caps_are_raised_on_purpose():
    s = load_scenario(SMALL)
    e = check_costs(s)
    assert e.uavs == len(s.uav) and e.plan_steps == (s.planner.t_max / s.planner.dt + 1) * e.uavs
    data = scenario_to_dict(s)
    data["planner"]["dt"] = 1e-5
    with pytest.raises(ScenarioError, match=r"raise \[caps\] plan_steps"):
        scenario_from_dict(data, base_dir=str(SMALL.parent))
    data["caps"] = {"plan_steps": 1e12, "memory_gb": 1e4}
    raised = scenario_from_dict(data, base_dir=str(SMALL.parent))
    assert estimate(raised).plan_steps > 5e7


def _start(tmp_path: Path, *args: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": "egl"}
    code = "import sys; from harness.cli import main; sys.exit(main())"
    return subprocess.Popen(
        [sys.executable, "-c", code, "-q", *args],
        cwd=tmp_path,
        env=env,
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
    )


@pytest.mark.parametrize(
    "sig, code, name", [(signal.SIGTERM, 143, "SIGTERM"), (signal.SIGHUP, 129, "SIGHUP")]
)
def test_a_signal_stops_a_run_like_ctrl_c(tmp_path, sig, code, name):
    out = tmp_path / "out"
    proc = _start(tmp_path, "plan", str(ROOT / "scenarios" / "simple.toml"), "--out", str(out))
    deadline = time.time() + 120
    while not (out / "terrain.npz").exists():  # planning has started
        assert proc.poll() is None and time.time() < deadline
        time.sleep(0.05)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code
    text = err.decode()
    assert text.count("\n") == 1
    assert text.startswith(f"uavform: interrupted ({name}) during plan; {out}")
    left = sorted(p.name for p in out.iterdir())
    assert left in (
        ["interrupted.json", "scenario.json", "terrain.npz"],
        ["interrupted.json", "plan.npz", "scenario.json", "terrain.npz"],
    )
    assert not any(".part" in p for p in left)
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_mujoco_writes_no_log_into_the_working_folder(tmp_path):
    code = (
        "import numpy as np, mujoco; from harness.mujoco_log import mujoco_log_off\n"
        "mujoco_log_off()\n"
        "m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><body><freejoint/>"
        '<geom size=".1"/></body></worldbody></mujoco>\')\n'
        "d = mujoco.MjData(m); d.qpos[0] = np.nan; mujoco.mj_step(m, d)\n"
        "assert d.warning[mujoco.mjtWarning.mjWARN_BADQPOS].number == 1\n"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, env=env, check=True, capture_output=True
    )
    assert list(tmp_path.iterdir()) == []


def test_every_error_is_one_line():
    import errno

    from harness.cli_guard import error_line

    known = (ScenarioError,)
    assert error_line(ScenarioError("a\nb   c", file="f.toml", key="[x] y"), known) == (
        "uavform: error: f.toml: [x] y: a b c"
    )
    full = OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), "runs/a/flight.npz")
    assert error_line(full, known) == (
        "uavform: error: runs/a/flight.npz: no space left on the device"
    )
    part = OSError(errno.EROFS, os.strerror(errno.EROFS), "runs/a/.flight.npz.k2x_1.part.npz")
    assert error_line(part, known) == "uavform: error: runs/a/flight.npz: Read-only file system"
    denied = PermissionError(errno.EACCES, os.strerror(errno.EACCES), "/ro/x")
    assert error_line(denied, known) == "uavform: error: /ro/x: Permission denied"
    assert error_line(MemoryError("Unable to allocate 14.0 TiB"), known).startswith(
        "uavform: error: out of memory: "
    )
    assert error_line(RecursionError(), known) == "uavform: error: the input is nested too deeply"
    mujoco_like = ValueError("Error: mesh not found\nObject name = hull, id = 0\n  line 3")
    assert error_line(mujoco_like, known) == (
        "uavform: error: internal error (ValueError: Error: mesh not found Object name = hull, "
        "id = 0 line 3); rerun with --debug for the traceback"
    )

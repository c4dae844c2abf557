"""scripts/smoke.py: the smoke set names a check that a release kills by a signal, and drops
pyproject's version bounds to reach the newest releases."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("smoke", ROOT / "scripts" / "smoke.py")
smoke = importlib.util.module_from_spec(spec)
spec.loader.exec_module(smoke)


def test_a_check_killed_by_a_signal_is_named(capsys):
    crash = "import os, signal; print('about to crash', flush=True); os.kill(os.getpid(), signal.SIGSEGV)"
    assert not smoke.run_check("segfaults", [sys.executable, "-c", crash], {})
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "smoke: segfaults: KILLED by SIGSEGV"
    assert "  | about to crash" in out


def test_a_failing_and_a_passing_check(capsys):
    assert not smoke.run_check("fails", [sys.executable, "-c", "raise SystemExit(3)"], {})
    assert smoke.run_check("passes", [sys.executable, "-c", "pass"], {})
    out = capsys.readouterr().out.splitlines()
    assert out == ["smoke: fails: FAILS (exit 3)", "smoke: passes: ok"]


def test_the_bounds_are_dropped_markers_kept():
    reqs = [
        "mujoco>=3.3,<4.1",
        "numba>=0.60,<0.69",
        'ray[default]>=2.9,<2.62; sys_platform == "linux"',
    ]
    assert smoke.unbounded(reqs) == ["mujoco", "numba", 'ray[default]; sys_platform == "linux"']


def test_the_smoke_build_expands_the_projects_own_extras():
    reqs = smoke.unbounded(smoke.project_requirements())
    assert not any(r.lower().startswith("uavform") for r in reqs), reqs  # not on the index
    assert {"rerun-sdk", "mcap", "pytest", "mujoco"} <= set(reqs)

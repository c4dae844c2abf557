"""Shared test set-up: offscreen rendering through EGL, the non-interactive matplotlib backend,
and ``setup_of``: a scenario file's checked ``Setup``, loaded once a session."""

from __future__ import annotations

import functools
import os
from pathlib import Path

import pytest

# Before anything imports mujoco or matplotlib.pyplot.
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("MPLBACKEND", "Agg")
# the planner's inner kernels get their Python wrappers: the tests call them one by one
# (planner.kernel_layout.INNER)
os.environ["UAVFORM_KERNEL_WRAPPERS"] = "1"

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


@functools.cache
def _setup_of(path: str, airframe: bool):
    from harness.setup import load_setup

    return load_setup(path, airframe=airframe)


@pytest.fixture(scope="session")
def setup_of():
    """``setup_of(name_or_path, airframe=True)``: the checked ``contract.setup.Setup`` of a
    scenario file (a bare name such as ``"small"`` is ``scenarios/small.toml``), loaded once a
    session and shared (the Setup is frozen: do not change what it holds)."""

    def load(name: str | Path, airframe: bool = True):
        path = Path(name)
        if path.suffix == "" and not path.exists():
            path = SCENARIOS / f"{name}.toml"
        return _setup_of(str(path.resolve()), airframe)

    return load

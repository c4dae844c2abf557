"""pytest plugin for users' own checks on a run, registered by the ``uavform`` distribution.

Fixtures:
- ``uavform_run``: a session-wide cache; ``uavform_run("scenarios/simple.toml")`` plans and flies
  the scenario once per test session (no video unless ``--uavform-video``) and returns the
  ``harness.run.RunResult``; later calls with the same arguments return the same result.

Helpers (``from harness.pytest_helpers import assert_bounds, assert_metric``) fail with the
bound's name, value and limit in the message.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from .run_folder import RunFolder


def pytest_addoption(parser):
    group = parser.getgroup("uavform")
    group.addoption(
        "--uavform-video", action="store_true", help=f"render {RunFolder.VIDEO} in uavform_run"
    )
    group.addoption(
        "--uavform-keep", default=None, help="keep uavform_run's run folders under this path"
    )


@pytest.fixture(scope="session")
def uavform_run(request, tmp_path_factory):
    cache: dict = {}
    video = request.config.getoption("--uavform-video")
    keep = request.config.getoption("--uavform-keep")

    def get(scenario, **kwargs):
        from harness.run import run

        key = (
            str(Path(scenario).resolve()) if not hasattr(scenario, "name") else id(scenario),
            tuple(sorted(kwargs.items())),
        )
        if key not in cache:
            stem = Path(scenario).stem if not hasattr(scenario, "name") else scenario.name
            root = Path(keep) if keep else tmp_path_factory.mktemp(f"uavform-{stem}")
            out = root / f"{stem}-{len(cache)}"
            cache[key] = run(scenario, out, video=kwargs.pop("video", video), **kwargs)
        return cache[key]

    return get

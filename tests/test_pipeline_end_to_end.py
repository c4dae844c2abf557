"""The pipeline end to end on the complex mission: one setup, planned and flown twice, gives the
same plan and the same flight bit for bit (every random draw comes from the scenario's seed, no
state is kept between runs), and the scores written into a run folder are those recomputed from
the folder's files alone."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).parents[1]


@pytest.mark.slow
def test_the_complex_mission_is_reproducible_and_scored_from_its_files(tmp_path):
    from harness import pipeline
    from harness.run_folder import RunFolder
    from scoring import compute_metrics

    setup = pipeline.prepare(ROOT / "scenarios" / "complex.toml")
    folder = RunFolder.claim(tmp_path / "run", RunFolder.RUN_FILES, whole=True)
    pipeline.world(setup, folder)
    plans = [pipeline.plan(setup, folder), pipeline.plan(setup)]
    flights = [pipeline.fly(setup, plans[0], folder), pipeline.fly(setup, plans[0])]
    for name in ("p", "v", "a"):
        np.testing.assert_array_equal(getattr(plans[0], name), getattr(plans[1], name))
    for name in ("p", "v", "rpy", "rotor_speed", "ref_p"):
        np.testing.assert_array_equal(getattr(flights[0], name), getattr(flights[1], name))
    written = pipeline.score(setup, plans[0], flights[0], folder)
    files = folder.read()
    again = compute_metrics(files.scenario, files.setup.world, files.plan, files.flight).to_json()
    assert again == files.metrics == written
    assert files.metrics["crashes"] == 0 and files.metrics["tracking_error_max"] < 1.0

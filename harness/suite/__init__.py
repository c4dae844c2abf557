"""Benchmark suites (``uavform suite``, docs/suite.md): many missions under many planners and
controllers, flown and scored, one leaderboard.

- ``missions``: the missions a suite names (files, folders, ``gen:KIND:SEEDS``);
- ``cells``: a cell (mission x planner x controller x run), its folder and its record;
- ``worker``: what a worker does with one mission's cells, kept warm between them;
- ``runner``: ``run_suite``, the claim, the resume, the backends (local processes or Ray);
- ``leaderboard``, ``figures``: ``leaderboard.csv``, ``.md``, ``.png``, the worst cells drawn.
"""

from .missions import SuiteError
from .runner import SuiteProgress, SuiteResult, run_suite

__all__ = ["SuiteError", "SuiteProgress", "SuiteResult", "run_suite"]

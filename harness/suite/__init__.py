"""Benchmark suites (``uavform suite``, docs/suite.md): many missions under many planners and
controllers, flown and scored, one leaderboard.

- ``missions``: the missions a suite names (files, folders, ``gen:KIND:SEEDS``);
- ``cells``: a cell (mission x planner x controller x run), its folder and its record;
- ``worker``: what a worker does with one mission's cells, kept warm between them;
- ``runner``: ``run_suite``, the claim, the resume, the backends (local processes or Ray);
- ``leaderboard``, ``figures``: ``leaderboard.csv``, ``.md``, ``.png``, the worst cells drawn.

Its names are imported when first asked for (``__getattr__``): a worker imports
``harness.suite.worker`` without the runner's figures (matplotlib) it never draws.
"""

__all__ = ["SuiteError", "SuiteProgress", "SuiteResult", "run_suite"]


def __getattr__(name: str):
    if name == "SuiteError":
        from .missions import SuiteError

        return SuiteError
    if name in __all__:
        from . import runner

        return getattr(runner, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

"""harness: the evaluation, on top of the pipeline; it may import every stage below it.

The complete input checks (``inputs``), the run and its folder (``run``, ``rundir``), scoring
against bounds recomputed from the saved arrays (``metrics``), the figures (``figures/``), the
offscreen renders and the video (``render/``), the report (``report``), campaigns
(``campaign/``), the benchmarks (``bench``), the command line (``cli``: the only place that
prints) and the pytest plugin and helpers (``pytest_plugin``, ``pytest_helpers``).
"""

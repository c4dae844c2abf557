"""harness: what a user sees and runs, on top of the stages; it may import every stage below it.

The one loader (``setup``, with the input checks of ``inputs``), the pipeline every command
picks its stages from (``pipeline``), the run folder (``run_folder``, ``run_files``) and the
main job (``run``), the figures (``figures/``), the offscreen renders and the video
(``render/``), the report (``report``), compare, campaigns (``campaign/``), exports, the viewer,
the benchmarks (``bench``), the command line (``cli``: the only place that prints) and the
pytest plugin and helpers (``pytest_plugin``, ``pytest_helpers``). The scores themselves are
the stage before, ``scoring``.
"""

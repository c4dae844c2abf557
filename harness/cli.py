"""The ``uavform`` command. The only place that prints, and turns exceptions into exit codes.

Exit codes: 0 done and every bound held; 1 done but a bound failed (the files are written);
2 bad input or a failure to run (one line on stderr; ``--debug`` adds the traceback).
"""

from __future__ import annotations

import argparse
import logging
import sys
import traceback
from pathlib import Path

from scoring.results import as_scores

from . import cli_compare, cli_export, cli_missions, cli_set, cli_suite, cli_view
from .bench import BENCHES
from .cli_guard import (
    OneLineParser,
    check_campaign_folder,
    check_out_file,
    check_video,
    count,
    error_line,
    interrupt_exit,
    positive_float,
    signals_as_interrupts,
    video_size,
)
from .headlines import headlines
from .progress import StageProgress
from .run_folder import RunFolder

EXIT_OK, EXIT_BOUND_FAILED, EXIT_ERROR = 0, 1, 2
# the command line's numbers: ranges no sensible job leaves ([caps] bounds the work within them)
VIDEO_SECONDS_MAX = 86400.0  # s, a day of video
VIDEO_FPS_MAX = 240  # frames per second: above every display's rate
RUNS_MAX = 10**9  # runs of a campaign or a compare cell ([caps] runs is the working bound)
WORKERS_MAX = 1024  # processes of a local campaign


def _parser() -> argparse.ArgumentParser:
    p = OneLineParser(
        prog="uavform",
        description="Multi-UAV formation path planning (Chen et al. 2014) evaluated in MuJoCo.",
    )
    p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bars")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _stage_parsers(sub)
    _campaign_parser(sub)
    cli_compare.add_parser(sub)
    cli_missions.add_parser(sub)
    cli_suite.add_parser(sub)
    b = sub.add_parser("bench", help="the performance figures, as JSON")
    b.add_argument("--out", type=Path, help="write the JSON here too")
    b.add_argument("--quick", action="store_true", help="smaller problem sizes")
    b.add_argument("--only", action="append", choices=BENCHES, metavar="NAME",
                   help=f"this benchmark alone (repeatable): {', '.join(BENCHES)}")  # fmt: skip
    cli_export.add_parser(sub)
    cli_view.add_parser(sub)
    return p


def _stage_parsers(sub) -> None:
    """run, plan, fly and render."""
    F = RunFolder
    r = sub.add_parser(
        "run", help="plan, fly, score, draw figures, render the video, write the report"
    )
    r.add_argument("scenario", type=Path)
    r.add_argument("--out", type=Path, help="run directory (default: a fresh runs/<name>-<time>)")
    r.add_argument("--no-video", action="store_true", help=f"skip {F.VIDEO}")
    _video_args(r)
    _planner_arg(r)
    cli_set.add_arg(r)

    pl = sub.add_parser("plan", help=f"plan only: {', '.join([*F.WORLD_FILES, *F.PLAN_FILES])}")
    pl.add_argument("scenario", type=Path)
    pl.add_argument("--out", type=Path)
    _planner_arg(pl)
    cli_set.add_arg(pl)

    f = sub.add_parser("fly", help=f"fly a saved plan in MuJoCo: {', '.join(F.FLIGHT_FILES)}")
    f.add_argument("scenario", type=Path)
    f.add_argument(
        "--plan",
        type=Path,
        required=True,
        help=f"a {F.PLAN}, a CSV (t,x,y,z[,vx,vy,vz,ax,ay,az] with a uav column) or a folder "
        "of <uav>.csv",
    )
    f.add_argument("--out", type=Path, help="default: the plan's folder")
    cli_set.add_arg(f)

    rd = sub.add_parser("render", help="figures, views, video and report again from a finished run")
    rd.add_argument("dir", type=Path)
    rd.add_argument("--no-video", action="store_true")
    _video_args(rd)


def _campaign_parser(sub) -> None:
    c = sub.add_parser("campaign", help="many perturbed runs: runs.csv, summary.json, figures")
    c.add_argument("scenario", type=Path)
    c.add_argument("--runs", type=count(1, RUNS_MAX), required=True)
    c.add_argument("--backend", choices=("local", "ray"), default="local")
    c.add_argument(
        "--workers",
        type=count(1, WORKERS_MAX),
        default=None,
        help="local: processes (default: the cores)",
    )
    c.add_argument(
        "--address", default=None, help="ray: cluster address (default: start a local one)"
    )
    c.add_argument("--out", type=Path)
    c.add_argument(
        "--resume", action="store_true", help="keep the finished rows of --out, run the rest"
    )


def _planner_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--planner",
        default=None,
        help="paper, uavform, an entry point of uavform.planners, or module:function "
        "(default: the scenario's [planner] method)",
    )


def _video_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--video-seconds",
        type=positive_float(VIDEO_SECONDS_MAX, " s"),
        default=60.0,
        help="video length (default 60 s)",
    )
    p.add_argument(
        "--video-fps", type=count(1, VIDEO_FPS_MAX), default=None, help="frames per second"
    )
    p.add_argument(
        "--video-size", type=video_size, default=None, metavar="WxH", help="pixels, e.g. 1280x720"
    )


def _video_options(args):
    from .pipeline import VideoOptions

    width, height = args.video_size or (None, None)  # each number checked by argparse
    return VideoOptions(seconds=args.video_seconds, fps=args.video_fps, width=width, height=height)


def _cmd_run(args, bars) -> int:
    from .run import run

    options = _video_options(args)
    setup = cli_set.setup_of(args)  # run() sets the planner's method (loading it once)
    check_video(options, setup.scenario, args)
    result = run(
        setup,
        args.out,
        video=not args.no_video,
        video_options=options,
        progress=bars,
        planner=args.planner,
    )
    bars.close()
    return _print_bounds(result.out, result.metrics)


def _cmd_plan(args, bars) -> int:
    from . import pipeline

    setup = cli_set.setup_of(args)
    with pipeline.stage("setup"):
        chosen = pipeline.choose(args.planner, setup.scenario)
    setup = pipeline.prepare(setup, chosen)
    folder = (
        RunFolder.fresh(setup.scenario.name)
        if args.out is None
        else RunFolder.claim(args.out, (*RunFolder.WORLD_FILES, *RunFolder.PLAN_FILES), whole=False)
    )
    with pipeline.marking(folder, ("world", "plan")):
        pipeline.world(setup, folder)
        result = pipeline.plan(setup, folder, bars, chosen)
    bars.close()
    print(
        f"plan: {len(result.names)} UAVs, {result.t[-1]:.1f} s mission, leader reached: {result.reached}"
    )
    print(f"wrote {folder.path}")
    return EXIT_OK if result.reached else EXIT_BOUND_FAILED


def _cmd_fly(args, bars) -> int:
    from contract.digest import check_plan_matches

    from . import pipeline
    from .plan_files import load_plan
    from .run_files import check_plan_fits

    setup = cli_set.setup_of(args)
    with pipeline.stage("setup"):  # the plan file checked before anything is written
        plan = load_plan(args.plan, setup.scenario)
        check_plan_matches(getattr(plan, "digest", None), setup.scenario, args.plan)
        check_plan_fits(plan, setup.scenario, args.plan)
    out = args.out or args.plan.parent
    # A CSV plan is written beside the flight as plan.npz, so the folder is a whole run.
    same = args.plan.suffix == ".npz" and out.resolve() == args.plan.parent.resolve()
    extra = () if same else (*RunFolder.WORLD_FILES, *RunFolder.PLAN_FILES)
    RunFolder(out).check_holds(setup.scenario)
    with pipeline.stage("setup"):  # the costliest check after every cheap one, nothing written
        pipeline.preflight(setup)  # the controller on its airframe
    folder = RunFolder.claim(out, (*RunFolder.FLIGHT_FILES, *extra), whole=False)
    world = not same or not folder.has(folder.SCENARIO)
    stages = (*(("world",) if world else ()), *(() if same else ("plan",)), "fly", "score")
    with pipeline.marking(folder, stages):
        if world:
            pipeline.world(setup, folder)
        if not same:
            folder.write_plan(plan)
        flight = pipeline.fly(setup, plan, folder, bars)
        metrics = pipeline.score(setup, plan, flight, folder)
    bars.close()
    return _print_bounds(folder.path, metrics)


def _cmd_render(args, bars) -> int:
    from . import pipeline
    from .interrupted import read_marker

    options = _video_options(args)
    files = RunFolder(args.dir).read(airframe=True)
    folder = RunFolder(files.folder)
    marker = read_marker(folder)  # an interrupted run: render what it lacks
    kept = marker is not None and folder.VIDEO not in marker["missing"] and folder.has(folder.VIDEO)
    video = not args.no_video and not kept
    if video:
        check_video(options, files.scenario, args)
    with pipeline.marking(folder, pipeline.output_stages(video)):
        pipeline.outputs(
            files.setup, files.plan, files.flight, files.metrics, folder,
            video=video, video_options=options, progress=bars,
        )  # fmt: skip
    bars.close()
    left = read_marker(folder) if marker is not None else None
    done = "" if marker is None else "; the interrupted run is finished"
    if left is not None:
        done = f"; still missing: {', '.join(left['missing'])} ({folder.INTERRUPTED})"
    print(f"wrote figures and report in {files.folder}{done}")
    return EXIT_OK


def _cmd_campaign(args, bars) -> int:
    from .campaign.runner import run_campaign
    from .pipeline import prepare

    setup = prepare(args.scenario)
    scenario = setup.scenario
    if args.runs > scenario.caps.runs:  # --runs is a whole number from 1 (argparse)
        from contract.errors import ScenarioError

        raise ScenarioError(
            f"{args.runs} runs is above the cap of {scenario.caps.runs} (raise [caps] runs to "
            "run it on purpose)",
            file=str(args.scenario),
            key="--runs",
        )
    if args.resume and args.out is not None:
        check_campaign_folder(args.out)
    summary = run_campaign(
        setup,
        runs=args.runs,
        backend=args.backend,
        out=args.out,
        workers=args.workers,
        address=args.address,
        resume=args.resume,
        progress=bars,
    )
    bars.close()
    print(
        f"campaign: {summary['runs']} runs, {summary['ok']} ok, success rate {summary['success_rate']:.2f}"
    )
    print(f"wrote {summary['out']}")
    # As for a run: 0 when every run held every bound, 1 when some did not (rows still written).
    return EXIT_OK if summary["ok"] == summary["runs"] else EXIT_BOUND_FAILED


def _cmd_bench(args, bars) -> int:
    from .bench import SCRIPTS, report_text, run_bench

    if not SCRIPTS.is_dir():  # an installed wheel: the benchmarks time the source's scenarios
        raise _InputError(
            f"the benchmarks ship with the source only ({SCRIPTS} is not here): run "
            "uavform bench from a clone of the repository (bash scripts/setup.sh)"
        )
    if args.out:
        check_out_file(args.out)
    # --out is written after each benchmark (atomically), and the JSON is printed whatever
    # became of the file: a write that failed late is named in the report, not lost.
    only = tuple(args.only) if args.only else BENCHES
    report = run_bench(quick=args.quick, out=args.out, only=only)
    print(report_text(report), end="")
    if "out_error" in report:
        print(f"uavform: error: {report['out_error']}", file=sys.stderr)
        return EXIT_ERROR
    return EXIT_OK


def _print_bounds(out: Path, metrics: dict) -> int:
    """Print the bounds table and where the run is; the exit code its bounds give."""
    scores = as_scores(metrics)
    for line in headlines(scores):
        print(line)
    print(f"{'bound':<30} {'value':>12} {'limit':>10}  result")
    for row in scores.bounds:
        value, limit = row.shown()
        print(f"{row.name:<30} {value:>12} {limit:>10}  {row.verdict}")
    print(f"wrote {out}")
    return EXIT_OK if scores.passed else EXIT_BOUND_FAILED


class _InputError(Exception):
    """Bad command-line input found by the CLI itself."""


_COMMANDS = {
    "run": _cmd_run,
    "plan": _cmd_plan,
    "fly": _cmd_fly,
    "render": _cmd_render,
    "campaign": _cmd_campaign,
    "bench": _cmd_bench,
    "export": cli_export.run,
    "view": cli_view.run,
    "compare": cli_compare.run,
    "missions": cli_missions.run,
    "suite": cli_suite.run,
}


def main(argv: list[str] | None = None) -> int:
    import os

    # Offscreen rendering needs the OpenGL platform chosen before mujoco is imported: EGL works
    # headless (Mesa llvmpipe on a CPU, the driver's EGL on a GPU). A user's choice stands.
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        args = _parser().parse_args(argv)
    except SystemExit as done:  # --help (0) or a usage error, already printed on one line
        return int(done.code or 0)
    # Our own messages at INFO; other libraries' (PyOpenGL, Ray) only from WARNING.
    logging.basicConfig(level=logging.WARNING, format="uavform: %(message)s", stream=sys.stderr)
    logging.getLogger("uavform").setLevel(logging.WARNING if args.quiet else logging.INFO)
    bars = StageProgress(enabled=not args.quiet, tty=sys.stderr.isatty())
    try:
        with signals_as_interrupts():
            from .mujoco_log import mujoco_log_off

            mujoco_log_off()  # MuJoCo's log file goes nowhere, not into the user's folder
            return _COMMANDS[args.command](args, bars)
    except KeyboardInterrupt as err:  # Ctrl-C, SIGTERM, SIGHUP
        bars.close()
        code, line = interrupt_exit(err)
        print(line, file=sys.stderr)
        return code
    except Exception as err:  # every failure becomes one line and exit 2
        bars.close()
        if args.debug:
            traceback.print_exc()
        print(error_line(err, _known_errors()), file=sys.stderr)
        return EXIT_ERROR


def _known_errors() -> tuple[type[BaseException], ...]:
    from contract.errors import ScenarioError

    from .run_folder import RunDirError

    known: list[type[BaseException]] = [ScenarioError, RunDirError, _InputError]
    try:
        from flight.controllers import ControllerNotFound
        from flight.external import ControllerFailed  # a plug-in that fails in flight
        from planner.api import PlanningError
        from planner.plugins import PlannerNotFound

        known += [PlanningError, PlannerNotFound, ControllerNotFound, ControllerFailed]
    except ImportError:
        pass
    return tuple(known)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

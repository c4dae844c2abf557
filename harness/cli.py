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

from . import cli_compare, cli_export, cli_view
from .bounds import row_values
from .cli_guard import (
    OneLineParser,
    check_campaign_folder,
    check_out_file,
    check_video,
    error_line,
    interrupt_exit,
    signals_as_interrupts,
)
from .progress import StageProgress

EXIT_OK, EXIT_BOUND_FAILED, EXIT_ERROR = 0, 1, 2


def _parser() -> argparse.ArgumentParser:
    p = OneLineParser(
        prog="uavform",
        description="Multi-UAV formation path planning (Chen et al. 2014) evaluated in MuJoCo.",
    )
    p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bars")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    r = sub.add_parser(
        "run", help="plan, fly, score, draw figures, render the video, write the report"
    )
    r.add_argument("scenario", type=Path)
    r.add_argument("--out", type=Path, help="run directory (default: a fresh runs/<name>-<time>)")
    r.add_argument("--no-video", action="store_true", help="skip flight.mp4")
    _video_args(r)
    _planner_arg(r)

    pl = sub.add_parser("plan", help="plan only: scenario.json, terrain.npz, plan.npz")
    pl.add_argument("scenario", type=Path)
    pl.add_argument("--out", type=Path)
    _planner_arg(pl)

    f = sub.add_parser("fly", help="fly a saved plan in MuJoCo: flight.npz, metrics.json")
    f.add_argument("scenario", type=Path)
    f.add_argument(
        "--plan",
        type=Path,
        required=True,
        help="a plan.npz, a CSV (t,x,y,z[,vx,vy,vz,ax,ay,az] with a uav column) or a folder of <uav>.csv",
    )
    f.add_argument("--out", type=Path, help="default: the plan's folder")

    rd = sub.add_parser("render", help="figures, views, video and report again from a finished run")
    rd.add_argument("dir", type=Path)
    rd.add_argument("--no-video", action="store_true")
    _video_args(rd)

    c = sub.add_parser("campaign", help="many perturbed runs: runs.csv, summary.json, figures")
    c.add_argument("scenario", type=Path)
    c.add_argument("--runs", type=int, required=True)
    c.add_argument("--backend", choices=("local", "ray"), default="local")
    c.add_argument(
        "--workers", type=int, default=None, help="local: processes (default: the cores)"
    )
    c.add_argument(
        "--address", default=None, help="ray: cluster address (default: start a local one)"
    )
    c.add_argument("--out", type=Path)
    c.add_argument(
        "--resume", action="store_true", help="keep the finished rows of --out, run the rest"
    )

    cli_compare.add_parser(sub)

    b = sub.add_parser("bench", help="the performance figures, as JSON")
    b.add_argument("--out", type=Path, help="write the JSON here too")
    b.add_argument("--quick", action="store_true", help="smaller problem sizes")
    cli_export.add_parser(sub)
    cli_view.add_parser(sub)
    return p


def _planner_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--planner",
        default=None,
        help="paper, uavform, an entry point of uavform.planners, or module:function "
        "(default: the scenario's [planner] method)",
    )


def _video_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--video-seconds", type=float, default=60.0, help="video length (default 60 s)")
    p.add_argument("--video-fps", type=int, default=None, help="frames per second")
    p.add_argument("--video-size", default=None, metavar="WxH", help="pixels, e.g. 1280x720")


def _video_options(args):
    from .run import VideoOptions

    width = height = None
    if args.video_size:
        try:
            width, height = (int(v) for v in args.video_size.lower().split("x"))
        except ValueError:
            raise _InputError(
                f"--video-size: expected WxH such as 1280x720, got {args.video_size!r}"
            ) from None
        if width < 16 or height < 16 or width % 2 or height % 2:
            raise _InputError(
                f"--video-size: width and height must be even and at least 16, got {args.video_size}"
            )
    if args.video_seconds <= 0 or (args.video_fps is not None and args.video_fps < 1):
        raise _InputError("--video-seconds and --video-fps must be positive")
    return VideoOptions(seconds=args.video_seconds, fps=args.video_fps, width=width, height=height)


def _cmd_run(args, bars) -> int:
    from .run import as_scenario, run

    options = _video_options(args)
    scenario = as_scenario(args.scenario)
    check_video(options, scenario, args)
    result = run(
        scenario,
        args.out,
        video=not args.no_video,
        video_options=options,
        progress=bars,
        planner=args.planner,
    )
    bars.close()
    return _print_bounds(result.out, result.metrics)


def _cmd_plan(args, bars) -> int:
    from .run import PLAN_FILES, WORLD_FILES, as_scenario, plan_stage, planned_scenario, write_world
    from .rundir import claim_dir, fresh_run_dir

    scenario = planned_scenario(as_scenario(args.scenario), args.planner)
    out = (
        fresh_run_dir(scenario.name)
        if args.out is None
        else claim_dir(args.out, (*WORLD_FILES, *PLAN_FILES), must_be_empty=False)
    )
    write_world(scenario, out)
    result = plan_stage(scenario, out, bars, args.planner)
    bars.close()
    print(
        f"plan: {len(result.names)} UAVs, {result.t[-1]:.1f} s mission, leader reached: {result.reached}"
    )
    print(f"wrote {out}")
    return EXIT_OK if result.reached else EXIT_BOUND_FAILED


def _cmd_fly(args, bars) -> int:
    from contract.digest import check_plan_matches

    from .plan_files import load_plan
    from .run import FLIGHT_FILES, PLAN_FILES, WORLD_FILES, as_scenario, fly_stage, write_world
    from .run_files import check_folder_scenario, check_plan_fits
    from .rundir import claim_dir

    scenario = as_scenario(args.scenario)
    plan = load_plan(args.plan, scenario)
    check_plan_matches(getattr(plan, "digest", None), scenario, args.plan)
    check_plan_fits(plan, scenario, args.plan)
    out = args.out or args.plan.parent
    # A CSV plan is written beside the flight as plan.npz, so the folder is a whole run.
    same = args.plan.suffix == ".npz" and out.resolve() == args.plan.parent.resolve()
    extra = () if same else (*WORLD_FILES, *PLAN_FILES)
    check_folder_scenario(out, scenario)
    out = claim_dir(out, (*FLIGHT_FILES, *extra), must_be_empty=False)
    if not same:
        write_world(scenario, out)
        plan.save(out / "plan.npz")
    elif not (out / "scenario.json").exists():
        write_world(scenario, out)
    _, metrics = fly_stage(scenario, plan, out, bars)
    bars.close()
    return _print_bounds(out, metrics)


def _cmd_render(args, bars) -> int:
    from .run import outputs_stage
    from .run_files import load_checked_run

    options = _video_options(args)
    result = load_checked_run(args.dir)
    check_video(options, result.scenario, args)
    outputs_stage(
        result.scenario,
        result.plan,
        result.flight,
        result.metrics,
        result.out,
        video=not args.no_video,
        video_options=options,
        progress=bars,
    )
    bars.close()
    print(f"wrote figures and report in {result.out}")
    return EXIT_OK


def _cmd_campaign(args, bars) -> int:
    from .campaign.runner import run_campaign
    from .run import as_scenario

    scenario = as_scenario(args.scenario)
    if args.runs < 1:
        raise _InputError("--runs: must be at least 1")
    if args.runs > scenario.caps.runs:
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
        scenario,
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
    report = run_bench(quick=args.quick, out=args.out)
    print(report_text(report), end="")
    if "out_error" in report:
        print(f"uavform: error: {report['out_error']}", file=sys.stderr)
        return EXIT_ERROR
    return EXIT_OK


def _print_bounds(out: Path, metrics: dict) -> int:
    """Print the bounds table and where the run is; the exit code its bounds give."""
    print(f"{'bound':<30} {'value':>12} {'limit':>10}  result")
    for row in metrics["bounds"]:
        value, limit = row_values(row)
        verdict = "pass" if row["pass"] else "FAIL" + (f": {row['why']}" if "why" in row else "")
        print(f"{row['name']:<30} {value:>12} {limit:>10}  {verdict}")
    print(f"wrote {out}")
    return EXIT_OK if all(r["pass"] for r in metrics["bounds"]) else EXIT_BOUND_FAILED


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

    from .rundir import RunDirError

    known: list[type[BaseException]] = [ScenarioError, RunDirError, _InputError]
    try:
        from planner.api import PlanningError
        from planner.plugins import PlannerNotFound

        known += [PlanningError, PlannerNotFound]
    except ImportError:
        pass
    return tuple(known)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

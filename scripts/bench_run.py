"""A whole ``uavform run scenarios/complex.toml``, video included, as a cold process.

One fresh Python process runs the command (imports, model compilation and every stage, a
fresh, empty numba cache directory so no JIT result is reused); its wall time, its CPU time
(user + system, children included: ffmpeg) and each stage's time, read from its progress lines
(``uavform: plan: 100 % in 12.3 s``), are reported. The unit it is measured against, in this
process right after: the bare ``mj_step`` loop of the same scene over the same simulated time
(timed over at most 120 s of it and scaled: the loop's cost per step does not change). With
``--quick`` the video is 10 s long instead of the default 60 s.

    python scripts/bench_run.py [--quick] [SCENARIO]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
COMPLEX = ROOT / "scenarios" / "complex.toml"
STAGE_LINE = re.compile(r"^uavform: (\w+): 100 % in ([0-9.]+) s$")


def cold_run(scenario: Path, out: Path, extra: list[str]) -> dict[str, Any]:
    """Wall and CPU s of ``uavform run`` in a fresh process, and its stages' s."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    env["NUMBA_CACHE_DIR"] = str(out.parent / "numba-cache")  # empty: nothing compiled before
    cmd = [sys.executable, "-m", "harness.cli", "run", str(scenario), "--out", str(out), *extra]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=ROOT, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode not in (0, 1):
        raise RuntimeError(f"uavform run exited {done.returncode}: {done.stderr.strip()[-300:]}")
    stages = {
        m.group(1): float(m.group(2))
        for line in done.stderr.splitlines()
        if (m := STAGE_LINE.match(line.strip()))
    }
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall_s": wall, "cpu_s": cpu, "stages_s": stages, "exit": done.returncode}


def bare_seconds(scenario_path: Path, simulated: float, cap: float = 120.0) -> tuple[float, Any]:
    """s of the bare mj_step loop of the scenario's scene over ``simulated`` s (timed over at
    most ``cap`` s, scaled), and the model."""
    import mujoco

    from harness.setup import load_setup
    from mjcf.scene import build_model

    setup = load_setup(scenario_path)
    model = build_model(setup.scenario, setup.world)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    n = round(min(simulated, cap) / model.opt.timestep)
    step = mujoco.mj_step
    t0 = time.perf_counter()
    for _ in range(n):
        step(model, data)
    return (time.perf_counter() - t0) * simulated / (n * model.opt.timestep), model


def measure(quick: bool = False, scenario: Path = COMPLEX) -> dict[str, Any]:
    from flight.loop import Flight
    from harness.bench import row
    from harness.run_folder import RunFolder

    extra = ["--video-seconds", "10"] if quick else []
    with tempfile.TemporaryDirectory() as tmp:
        run = cold_run(scenario, Path(tmp) / "run", extra)
        flight = Flight.load(RunFolder(Path(tmp) / "run") / RunFolder.FLIGHT)
        simulated = float(flight.t[-1] - flight.t[0])
        uavs = len(flight.names)
    bare, model = bare_seconds(scenario, simulated)
    stages = run["stages_s"]
    rest = run["wall_s"] - sum(stages.values())
    out: dict[str, Any] = {
        "status": "ok",
        "scenario": str(scenario.relative_to(ROOT) if scenario.is_relative_to(ROOT) else scenario),
        "command": "uavform run " + " ".join([scenario.name, *extra]),
        "uavs": uavs,
        "simulated_s": round(simulated, 3),
        "physics_dt_s": float(model.opt.timestep),
        "wall_s": round(run["wall_s"], 2),
        "cpu_s": round(run["cpu_s"], 2),
        "stages_s": {k: round(v, 2) for k, v in stages.items()},
        "other_s": round(rest, 2),  # imports, world, figures, views, report
        "bare_mj_step_s": round(bare, 3),
        "ratio_to_bare": round(run["wall_s"] / bare, 3),
        "stage_ratio_to_bare": {k: round(v / bare, 3) for k, v in stages.items()},
        "load_average": round(os.getloadavg()[0], 2),
    }
    parts = ", ".join(f"{k} {v:.1f} s" for k, v in stages.items())
    video = "a 10 s video" if quick else "the default 60 s video"
    out["table"] = [
        row(
            f"a cold `{out['command']}` process, {video} included, against the bare "
            f"`mj_step` loop of its {simulated:.0f} s flight",
            f"{run['wall_s']:.1f} s wall ({parts}, the rest {rest:.1f} s), {run['cpu_s']:.1f} s "
            f"CPU; the bare loop {bare:.1f} s",
            run["wall_s"] / bare,
            dt=out["physics_dt_s"],
            uavs=uavs,
            worlds=1,
            aim="<= 45 s wall",
        )
    ]
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", type=Path, default=COMPLEX)
    ap.add_argument("--quick", action="store_true", help="a 10 s video instead of 60 s")
    args = ap.parse_args(argv)
    json.dump(measure(args.quick, args.scenario.resolve()), sys.stdout, indent=2)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

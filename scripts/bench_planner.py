"""The planner's compiled loop (planner.compiled, numba): its time a step and a mission.

    python scripts/bench_planner.py [SCENARIO ...] [--repeats N] [--no-cold] [--json FILE]

For each scenario (default: the shipped complex and simple ones) it builds the world first (the
terrain's nearest-point table is the world's, not the planner's, cost) and the kernel is
loaded (the JIT's cost is measured apart), then, in one process, N times (default 3) in turn:
``planner.mission.Mission.of`` alone (the guide path, the gains) and the whole compiled plan, each
on process CPU time (the numpy loop it replaced is gone: compare with an older checkout's run).
It reports medians and spreads (min-max): per step, the whole plan and the loop alone (the plan
less ``Mission.of``), the whole compiled plan as a share of the simulated mission,
the terrain and zone queries, the timestep and the number of UAVs. The JIT's cost is measured
in fresh processes on an empty numba cache (cold: compile and write it) and then on that
cache (warm: load it), so that it never mixes with the plan's timing.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = [ROOT / "scenarios" / "complex.toml", ROOT / "scenarios" / "simple.toml"]
AIM_STEP_US = 40.0  # us a step (the aim: 10x the numpy loop's 0.40 ms)
AIM_SHARE = 0.2  # % of the simulated mission, CPU, JIT included (the aim)
_JIT_PROBE = (
    "import time; t0 = time.perf_counter(); from planner import compiled; "
    "s = compiled.warm(compiled.WARM[:1]); print(s, time.perf_counter() - t0)"
)


def jit_cost() -> dict:
    """Seconds of the kernel's JIT in fresh processes: cold (an empty numba cache: compile and
    write it) and warm (load it), each as warm()'s own time and with the imports."""
    from contract.probe import cold_and_warm

    out = {}
    for kind, stdout in cold_and_warm(_JIT_PROBE, ROOT).items():
        jit, total = (float(x) for x in stdout.split()[-2:])
        out[f"{kind}_jit_s"], out[f"{kind}_import_and_jit_s"] = round(jit, 3), round(total, 3)
    return out


def _cpu(fn):
    t0 = time.process_time()
    result = fn()
    return time.process_time() - t0, result


def _summary(values: list[float], scale: float = 1.0, digits: int = 4) -> dict:
    return {
        "median": round(statistics.median(values) * scale, digits),
        "min": round(min(values) * scale, digits),
        "max": round(max(values) * scale, digits),
    }


def bench(path: Path, repeats: int = 3) -> dict:
    """The compiled plan of one scenario, ``repeats`` times."""
    from harness.setup import load_scenario
    from planner import compiled, core
    from planner.mission import Mission
    from terrain.scenario_world import build_scenario_world

    scenario = load_scenario(path)
    t0 = time.perf_counter()
    world = build_scenario_world(scenario)
    world.nearest(scenario.starts)  # the terrain's search table, before any clock starts
    world_s = time.perf_counter() - t0
    compiled.warm()  # the JIT (or its cache) outside the plans' timing: see jit_cost
    mission, compiled_s = [], []
    for _ in range(repeats):
        mission.append(_cpu(lambda: Mission.of(scenario, world))[0])
        cpu, fast = _cpu(lambda: core.run(scenario, world))
        compiled_s.append(cpu)
    steps = len(fast.t)
    simulated = float(fast.t[-1] - fast.t[0])
    m = statistics.median(mission)
    loop_c = [max(c - m, 1e-12) / steps for c in compiled_s]
    return {
        "scenario": scenario.name,
        "steps": steps,
        "dt_s": float(scenario.planner.dt),
        "uavs": int(scenario.starts.shape[0]),
        "simulated_s": round(simulated, 1),
        "repeats": repeats,
        "world_build_s": round(world_s, 3),
        "mission_of_cpu_s": _summary(mission, digits=3),
        "compiled_plan_cpu_s": _summary(compiled_s, digits=3),
        "compiled_us_per_step": _summary([c / steps for c in compiled_s], 1e6, 1),
        "compiled_loop_us_per_step": _summary(loop_c, 1e6, 2),
        "compiled_share_percent": round(100.0 * statistics.median(compiled_s) / simulated, 4),
        "terrain_queries": fast.queries,
        "zone_query_steps": fast.zone_queries,
    }


def _rows(rows: list[dict], jit: dict | None) -> list[dict]:
    from harness.bench import row

    table = []
    for r in rows:
        c, lc = r["compiled_us_per_step"], r["compiled_loop_us_per_step"]
        table.append(
            row(
                f"planner step, compiled ({r['scenario']}, {r['steps']} steps)",
                f"{c['median']:.1f} us a step (whole plan, median of {r['repeats']}, "
                f"{c['min']:.1f}-{c['max']:.1f}); the loop alone {lc['median']:.2f} us; "
                f"{r['terrain_queries']} terrain queries",
                c["median"] / AIM_STEP_US,
                dt=r["dt_s"],
                uavs=r["uavs"],
                worlds=1,
                aim=f"<= {AIM_STEP_US:g} us a step (>= 10x)",
            )
        )
        share = r["compiled_share_percent"]
        cold = "" if jit is None else (
            f"; with a cold JIT (+{jit['cold_jit_s']:.1f} s) "
            f"{100.0 * (r['compiled_plan_cpu_s']['median'] + jit['cold_jit_s']) / r['simulated_s']:.2f} %"
        )  # fmt: skip
        table.append(
            row(
                f"planning the {r['scenario']} mission, compiled ({r['simulated_s']:.0f} s)",
                f"{r['compiled_plan_cpu_s']['median']:.2f} s CPU: {share:.3f} % of the mission"
                f"{cold}",
                r["compiled_plan_cpu_s"]["median"] / r["simulated_s"],
                dt=r["dt_s"],
                uavs=r["uavs"],
                worlds=1,
                aim=f"<= {AIM_SHARE:g} % of the mission (CPU, JIT included)",
            )
        )
    if jit is not None:
        table.append(
            row(
                "planner kernel JIT, the default method (numba, fresh process)",
                f"cold {jit['cold_jit_s']:.1f} s (empty cache; {jit['cold_import_and_jit_s']:.1f}"
                f" s with the imports), warm {jit['warm_jit_s']:.2f} s (cached; "
                f"{jit['warm_import_and_jit_s']:.2f} s with the imports)",
                None,
                aim="small against the 45 s cold run",
            )
        )
    return table


def measure(quick: bool = False) -> dict:
    """For ``uavform bench``: the simple scenario once (quick), or both shipped ones 3 times
    and the JIT's cold and warm cost."""
    paths, repeats = (DEFAULT[1:], 1) if quick else (DEFAULT, 3)
    jit = None if quick else jit_cost()
    rows = [bench(p, repeats) for p in paths]
    return {"scenarios": rows, "jit": jit, "table": _rows(rows, jit)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenarios", nargs="*", type=Path, default=DEFAULT)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--no-cold", action="store_true", help="skip the JIT's fresh processes")
    parser.add_argument("--json", type=Path, default=None, help="also write the rows here")
    args = parser.parse_args(argv)
    jit = None if args.no_cold else jit_cost()
    rows = [bench(p, args.repeats) for p in args.scenarios]
    print(
        f"{'scenario':<10}{'steps':>7}{'dt s':>6}{'UAVs':>5}{'compiled us':>12}"
        f"{'loop c us':>10}{'share %':>9}{'terrain q':>10}"
    )
    for r in rows:
        print(
            f"{r['scenario']:<10}{r['steps']:>7}{r['dt_s']:>6g}{r['uavs']:>5}"
            f"{r['compiled_us_per_step']['median']:>12.1f}"
            f"{r['compiled_loop_us_per_step']['median']:>10.2f}"
            f"{r['compiled_share_percent']:>9.3f}{r['terrain_queries']:>10}"
        )
        for key in ("compiled_us_per_step", "compiled_loop_us_per_step"):
            s = r[key]
            print(f"  {key}: median {s['median']}, spread {s['min']}-{s['max']} ({r['repeats']}x)")
    if jit is not None:
        print(
            f"JIT: cold {jit['cold_jit_s']:.2f} s ({jit['cold_import_and_jit_s']:.2f} s with the "
            f"imports), warm {jit['warm_jit_s']:.2f} s ({jit['warm_import_and_jit_s']:.2f} s)"
        )
        for r in rows:
            cold = r["compiled_plan_cpu_s"]["median"] + jit["cold_jit_s"]
            print(f"  {r['scenario']}: plan + cold JIT {cold:.2f} s = "
                  f"{100.0 * cold / r['simulated_s']:.3f} % of {r['simulated_s']:.0f} s")  # fmt: skip
    if args.json:
        from contract.atomic import save_json

        save_json(args.json, {"planner": rows, "jit": jit})
    return 0


if __name__ == "__main__":
    sys.exit(main())

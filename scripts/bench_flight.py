"""Benchmark of the flight loop: ``flight.loop.fly`` against the bare ``mj_step`` loop.

Side by side in one process, alternated over repeats (``flight.bench.flight_speed``): the bare
``mj_step`` loop of the model ``fly`` flies (hovering at the starts), the bare replay of the
flight's own physics (its recorded ctrl and applied forces, the C ``mj_step`` from compiled
code: the same states, nothing but physics) and ``fly`` (its compiled loop, numba,
``flight.compiled``), over the same simulated time:
five UAVs over the complex scenario's terrain, physics_dt 0.002 s, control_dt 0.01 s, log_dt
0.1 s, 60 s simulated (20 s with ``--quick``), median and spread of 3 repeats. ``--jit`` also
times numba's compile of the kernel in fresh processes, cold (empty cache) and warm.

    python scripts/bench_flight.py [--quick] [--seconds S] [--repeat N] [--jit] [--json FILE]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SIMPLE = ROOT / "scenarios" / "simple.toml"
COMPLEX = ROOT / "scenarios" / "complex.toml"
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


def _load(path: Path):
    try:
        from harness.setup import load_scenario
    except ImportError:  # before the harness's split
        from harness.inputs import load_scenario
    return load_scenario(path)


def world_of_scenario(scenario):
    """The scenario's terrain world (``terrain.scenario_world``)."""
    import terrain.scenario_world as sw

    build = getattr(sw, "build_scenario_world", None) or sw.world_of
    return build(scenario)


def simple_scenario():
    """The simple scenario."""
    return _load(SIMPLE)


def simple_world(scenario):
    """Its terrain's world; a flat ground of our own if ``terrain.world`` is missing."""
    try:
        return world_of_scenario(scenario)
    except ImportError:
        from mjcf.flat import flat_world

        return flat_world(scenario)


def synthetic_plan(scenario, duration: float = 1000.0):
    """Straight climbs from the starts to herringbone slots behind the target."""
    from flight.bench import synthetic_plan as plan

    return plan(scenario, duration)


def measure(
    quick: bool = False, seconds: float | None = None, repeat: int = 3, jit: bool = False
) -> dict:
    """The figures, as a dict (``uavform bench`` calls this): ``flight.bench.flight_speed``
    on the complex scenario, and numba's compile cold and warm with ``jit``."""
    from flight.bench import flight_speed, jit_cost

    seconds = seconds if seconds is not None else (20.0 if quick else 60.0)
    scenario = _load(COMPLEX)
    result = flight_speed(scenario, world_of_scenario(scenario), seconds=seconds, repeat=repeat)
    if jit:
        result["jit"] = jit_cost()
    from harness.bench import row

    r = result
    what = (
        f"flying {r['uavs']} quadrotors {r['simulated_s']:.0f} s over the complex terrain "
        f"({r['plant']} plant, {r['controller']} controller at {1 / r['control_dt_s']:g} Hz, "
        f"logs at {1 / r['log_dt_s']:g} Hz), against the bare `mj_step` loop of the same model "
        "over the same states"
    )
    table = [
        row(
            what + ": the compiled loop (the default)",
            f"loop {r['compiled_loop_s']['median']:.3f} s against {r['replay_s']['median']:.3f} s "
            f"for the bare C mj_step replay of its own physics (the same states bit for bit), "
            f"median of {r['repeats']} ({r['ratio_compiled_loop_to_replay']['min']:.2f}-"
            f"{r['ratio_compiled_loop_to_replay']['max']:.2f}x); "
            f"{r['ratio_compiled_loop_to_bare']['median']:.2f}x the bare loop hovering at the "
            f"starts ({r['bare_s']['median']:.3f} s, {r['bare_us_per_step']:.2f} us a step; a "
            f"flight's physics costs {r['ratio_replay_to_bare']['median']:.2f}x hovering's); "
            f"whole fly() {r['ratio_compiled_whole_to_bare']['median']:.2f}x hovering",
            r["ratio_compiled_loop_to_replay"]["median"],
            dt=r["physics_dt_s"],
            uavs=r["uavs"],
            worlds=1,
            aim="<= 1.1x",
        ),
    ]
    return {"status": "ok", "table": table, **result}


def _line(label: str, spread: dict, unit: str = "s") -> str:
    return (
        f"{label:<30} {spread['median']:8.3f} {unit}  "
        f"(min {spread['min']:.3f}, max {spread['max']:.3f}; all {spread['all']})"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="20 s simulated instead of 60 s")
    ap.add_argument("--seconds", type=float, help="simulated seconds")
    ap.add_argument("--repeat", type=int, default=3, help="rounds of the three (default 3)")
    ap.add_argument("--jit", action="store_true", help="also time numba's compile, cold and warm")
    ap.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    args = ap.parse_args(argv)
    r = measure(quick=args.quick, seconds=args.seconds, repeat=args.repeat, jit=args.jit)
    print(
        f"{r['scenario']}: {r['uavs']} UAVs, 1 world, {r['simulated_s']:.1f} s simulated, "
        f"physics_dt {r['physics_dt_s']} s ({r['physics_steps']} steps), control_dt "
        f"{r['control_dt_s']} s, log_dt {r['log_dt_s']} s, {r['plant']} plant, "
        f"{r['controller']} controller; median of {r['repeats']} (min, max)"
    )
    print(
        _line("bare mj_step loop (hover)", r["bare_s"]) + f"  {r['bare_us_per_step']:.2f} us/step"
    )
    same = "same states" if r["replay_same_states"] else "STATES DIFFER"
    print(_line("bare replay of the flight", r["replay_s"]) + f"  ({same})")
    print(_line("fly, compiled loop: loop", r["compiled_loop_s"]))
    print(_line("fly, compiled: setup", r["compiled_setup_s"]))
    print(_line("ratio compiled loop / bare", r["ratio_compiled_loop_to_bare"], "x"))
    print(_line("ratio compiled loop / replay", r["ratio_compiled_loop_to_replay"], "x"))
    print(_line("ratio replay / bare", r["ratio_replay_to_bare"], "x"))
    print(_line("ratio compiled whole / bare", r["ratio_compiled_whole_to_bare"], "x"))
    print(_line("ratio compiled loop CPU / bare", r["ratio_compiled_loop_cpu_to_bare_cpu"], "x"))
    cpu = r["ratio_compiled_loop_cpu_to_replay_cpu"]
    print(_line("ratio compiled loop CPU / replay", cpu, "x"))
    print(f"tracking error max {r['tracking_error_max_m']:.4f} m, crashes {r['crashes']}")
    for what, j in r.get("jit", {}).items():
        print(
            f"numba {what}: import numba {j['import_numba_s']:.3f} s, flight.compiled "
            f"{j['import_module_s']:.3f} s, kernel's first call {j['first_call_s']:.3f} s"
        )
    if args.json:
        from contract.atomic import save_json

        save_json(args.json, r)
    return 0


if __name__ == "__main__":
    sys.exit(main())

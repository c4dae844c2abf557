"""The leader's planned path length against the shortest collision-free path (aim: <= 1.25).

    python scripts/shortest_path.py [SCENARIO] [--plan PLAN.npz] [--h-xy 25] [--h-z 12.5]

The reference is ``planner.reference.shortest_path``: Dijkstra on a 3-D grid with the same
clearance and zones (no margin), string pulling and an elastic band. Its length is an upper
bound of the true shortest; the straight segment start-target is a lower bound. Both ratios
are printed.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    from harness.setup import load_setup
    from planner import Plan, plan
    from planner.reference import shortest_path

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "scenario", nargs="?", type=Path, default=ROOT / "scenarios" / "complex.toml"
    )
    parser.add_argument("--plan", type=Path, default=None, help="a saved plan.npz (else plan)")
    parser.add_argument("--h-xy", type=float, default=25.0, help="m, horizontal grid cell")
    parser.add_argument("--h-z", type=float, default=12.5, help="m, vertical grid cell")
    args = parser.parse_args(argv)
    setup = load_setup(args.scenario, airframe=False)
    s, world = setup.scenario, setup.world
    pl = Plan.load(args.plan) if args.plan else plan(s, world)
    leader = float(np.linalg.norm(np.diff(pl.p[0], axis=0), axis=1).sum())
    t0 = time.perf_counter()
    ref = shortest_path(
        world,
        s.world,
        s.terrain.clearance,
        s.starts[0],
        s.target.position,
        h_xy=args.h_xy,
        h_z=args.h_z,
    )
    took = time.perf_counter() - t0
    print(f"{s.name}: leader path {leader:.1f} m")
    print(
        f"  shortest-path estimate {ref.length:.1f} m (grid {args.h_xy:g} x {args.h_xy:g} x "
        f"{args.h_z:g} m, {took:.1f} s): ratio {leader / ref.length:.3f}"
    )
    print(
        f"  straight segment {ref.straight:.1f} m (lower bound): ratio {leader / ref.straight:.3f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Nearest-point queries of the world: the vectorised path against a plain Python loop.

    python scripts/bench_terrain.py [SCENARIO] [--points N] [--loop-points M] [--quick] [--json FILE]

Builds the scenario's world (default: the shipped complex one: terrain at 25 m over 4.5 x 5.5
km, 3 zones, so K = 4 obstacles), then times in the same process, alternating, best of three:

- ``world.nearest`` on N random points of the box above the surface (z uniform between the
  surface and the box top), chunked as the library does;
- the reference: a per-point, per-obstacle loop of scalar Python math (the same algorithm as
  ``terrain.nearest``, transliterated, and the zones' closed forms) on M of those points; its
  answers must equal the vectorised ones (the largest difference is reported);
- batches of 5 points (the planner's call: one point per UAV).

Rates are point-obstacle queries per second (points x K / seconds), on process CPU time (the
better number on a shared machine) and wall time. Unless ``--quick``, it also measures the
accuracy on 2000 points against a brute force over the surface sampled 8 times per cell.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT / "scenarios" / "complex.toml"


# -- the reference: scalar Python, one point and one obstacle at a time --------------------------


class _Scalar:
    """``terrain.nearest.TerrainSearch.nearest`` for one point, in plain Python floats."""

    def __init__(self, search):
        from terrain import surface_descent as tn

        self.s, self.tn = search, tn
        g = search.grid
        self.g = g
        self.a, self.b, self.c, self.e = (v.tolist() for v in (g.a, g.b, g.c, g.e))
        self.sxx, self.syy, self.sxy = g.sxx.tolist(), g.syy.tolist(), g.sxy.tolist()
        self.z = g.z.tolist()
        self.px, self.py = search.px.tolist(), search.py.tolist()
        self.corners = search._corners.ravel().tolist()

    def cell(self, x, y):
        g = self.g
        tx, ty = (x - g.x0) * (1.0 / g.dx), (y - g.y0) * (1.0 / g.dy)
        i, j = min(int(tx), g.nx - 2), min(int(ty), g.ny - 2)
        return j * (g.nx - 1) + i, tx - i, ty - j

    def height(self, x, y):
        k, u, v = self.cell(x, y)
        return self.a[k] + self.b[k] * u + (self.c[k] + self.e[k] * u) * v

    def clamp(self, x, y):
        g = self.g
        return min(max(x, g.x0), g.x1), min(max(y, g.y0), g.y1)

    @staticmethod
    def newton(gx, gy, hxx, hyy, hxy, floor):
        half = 0.5 * (hxx + hyy)
        lmin = half - math.sqrt(max(half * half - (hxx * hyy - hxy * hxy), 0.0))
        shift = max(floor - lmin, 0.0)
        hxx, hyy = hxx + shift, hyy + shift
        inv = 1.0 / (hxx * hyy - hxy * hxy)
        return (hxy * gy - hyy * gx) * inv, (hxy * gx - hxx * gy) * inv

    def step(self, q, x, y):
        g = self.g
        k, u, v = self.cell(x, y)
        b, c, e = self.b[k], self.c[k], self.e[k]
        h = self.a[k] + b * u + (c + e * u) * v
        hx, hy = (b + e * v) / g.dx, (c + e * u) / g.dy
        r = h - q[2]
        sx, sy = self.newton(
            (x - q[0]) + r * hx, (y - q[1]) + r * hy, 1.0 + hx * hx + r * self.sxx[k],
            1.0 + hy * hy + r * self.syy[k], hx * hy + r * self.sxy[k], 0.25,
        )  # fmt: skip
        scale = min(1.0, 8.0 * max(g.dx, g.dy) / math.sqrt(sx * sx + sy * sy + 1e-300))
        return sx * scale, sy * scale, h

    def f(self, q, x, y, h):
        return (x - q[0]) ** 2 + (y - q[1]) ** 2 + (h - q[2]) ** 2

    def descend(self, q, x, y):
        h = self.height(x, y)
        f = self.f(q, x, y, h)
        settled = (self.tn.SETTLED * min(self.g.dx, self.g.dy)) ** 2
        for _ in range(self.tn.DESCENT_STEPS):
            sx, sy, _ = self.step(q, x, y)
            moved = False
            for t in self.tn.FRACTIONS:
                tx, ty = self.clamp(x + t * sx, y + t * sy)
                th = self.height(tx, ty)
                tf = self.f(q, tx, ty, th)
                if tf < f:
                    x, y, h, f, moved = tx, ty, th, tf, True
                    break
                if t == 1.0 and sx * sx + sy * sy < settled:
                    break
            if not moved or sx * sx + sy * sy < settled:
                break
        return x, y, h, f

    def polish(self, q, x, y, h, f):
        g = self.g
        dx, dy, nx = g.dx, g.dy, g.nx
        bx, by = min(2, g.nx - 1), min(2, g.ny - 1)
        i0 = min(max(round((x - g.x0) / dx) - 1, 0), g.nx - 1 - bx)
        j0 = min(max(round((y - g.y0) / dy) - 1, 0), g.ny - 1 - by)
        best = (f, x, y, h)
        for r in range(by + 1):
            for c in range(bx + 1):
                ax, ay, az = (
                    g.x0 + (i0 + c) * dx,
                    g.y0 + (j0 + r) * dy,
                    self.z[(j0 + r) * nx + i0 + c],
                )
                for ux, uy, off, ok in ((dx, 0.0, 1, c < bx), (0.0, dy, nx, r < by)):
                    if not ok:
                        continue
                    dz = self.z[(j0 + r) * nx + i0 + c + off] - az
                    t = ((q[0] - ax) * ux + (q[1] - ay) * uy + (q[2] - az) * dz) / (
                        ux * ux + uy * uy + dz * dz
                    )
                    t = min(max(t, 0.0), 1.0)
                    p = (ax + t * ux, ay + t * uy, az + t * dz)
                    pf = self.f(q, *p)
                    if pf < best[0]:
                        best = (pf, *p)
        for r in range(by):
            for c in range(bx):
                k = (j0 + r) * (nx - 1) + i0 + c
                ox, oy = g.x0 + (i0 + c) * dx, g.y0 + (j0 + r) * dy
                p = self.interior(
                    q,
                    k,
                    ox,
                    oy,
                    min(max((x - ox) / dx, 0.0), 1.0),
                    min(max((y - oy) / dy, 0.0), 1.0),
                )
                pf = self.f(q, *p)
                if pf < best[0]:
                    best = (pf, *p)
        return best

    def interior(self, q, k, ox, oy, u, v):
        dx, dy = self.g.dx, self.g.dy
        a, b, c, e = self.a[k], self.b[k], self.c[k], self.e[k]
        for _ in range(self.tn.POLISH_STEPS):
            hu, hv = b + e * v, c + e * u
            r = a + b * u + hv * v - q[2]
            su, sv = self.newton(
                dx * (u * dx - (q[0] - ox)) + r * hu, dy * (v * dy - (q[1] - oy)) + r * hv,
                dx * dx + hu * hu, dy * dy + hv * hv, hu * hv + r * e, 0.25 * min(dx, dy) ** 2,
            )  # fmt: skip
            u, v = min(max(u + su, 0.0), 1.0), min(max(v + sv, 0.0), 1.0)
        return ox + u * dx, oy + v * dy, a + b * u + (c + e * u) * v

    def polished(self, q, x, y, h, f):
        g = self.g
        for _ in range(self.tn.POLISH_ROUNDS):
            pf, px, py, pz = self.polish(q, x, y, h, f)
            far = abs(px - x) > 0.5 * g.dx or abs(py - y) > 0.5 * g.dy
            x, y, h, f = px, py, pz, pf
            if not far:
                break
        return x, y, h, f

    def nearest(self, q):
        s, g = self.s, self.g
        t = [min(max((q[k] - s.lo[k]) / s.d[k], 0.0), s.n[k] - 1.0) for k in range(3)]
        base = [min(int(t[k]), int(s.n[k]) - 2) for k in range(3)]
        flat = (base[2] * int(s.n[1]) + base[1]) * int(s.n[0]) + base[0]
        seeds = [(self.px[flat + o], self.py[flat + o]) for o in self.corners]
        seeds.append(self.clamp(q[0], q[1]))
        moved = []
        for x0, y0 in seeds:
            sx, sy, h0 = self.step(q, x0, y0)
            x1, y1 = self.clamp(x0 + sx, y0 + sy)
            f0, f1 = self.f(q, x0, y0, h0), self.f(q, x1, y1, self.height(x1, y1))
            moved.append((f1, x1, y1) if f1 < f0 else (f0, x0, y0))
        near = 2.25 * max(g.dx, g.dy) ** 2
        found = []
        for k, (fk, xk, yk) in enumerate(moved):
            dominated = any(
                (xk - xj) ** 2 + (yk - yj) ** 2 < near and (fj < fk or (fj == fk and j < k))
                for j, (fj, xj, yj) in enumerate(moved)
                if j != k
            )
            if not dominated:
                found.append(self.descend(q, xk, yk))
        bx, by, _, bf = min(found, key=lambda r: r[3])  # the first of equals, as argmin
        margin, frac = self.tn.RIVALS
        best = None
        for x, y, h, f in found:
            first = (x, y, f) == (bx, by, bf)
            rival = math.sqrt(f) <= math.sqrt(bf) * (1.0 + frac) + margin and (
                (x - bx) ** 2 + (y - by) ** 2 > max(g.dx, g.dy) ** 2
            )
            if first or rival:
                r = self.polished(q, x, y, h, f)
                if best is None or r[3] < best[3]:
                    best = r
        x, y, h, f = best
        return (x, y, h), math.sqrt(f)


def _dome_distance(zone, q):
    cx, cy, cz = zone.center
    wx, wy, h = q[0] - cx, q[1] - cy, q[2] - cz
    rho, dist = math.hypot(wx, wy), math.sqrt(wx * wx + wy * wy + h * h)
    if h >= 0.0:
        if dist <= zone.radius and h <= zone.radius - dist:
            return -h
        return dist - zone.radius
    if rho <= zone.radius:
        return -h
    return math.hypot(rho - zone.radius, h)


def _cylinder_distance(zone, q):
    dr = math.hypot(q[0] - zone.center[0], q[1] - zone.center[1]) - zone.radius
    z0, z1 = zone.z
    dz = q[2] - z1 if q[2] - z1 >= z0 - q[2] else z0 - q[2]
    if dr <= 0.0 and dz <= 0.0:
        return max(dr, dz)
    if dr > 0.0 and dz > 0.0:
        return math.hypot(dr, dz)
    return max(dr, dz)


def _loop(world, scalar, points):
    """(M, K) signed distances, one point and one obstacle at a time."""
    from terrain import Dome

    out = []
    for q in points.tolist():
        (_, _, _), d = scalar.nearest(q)
        row = [d if q[2] >= scalar.height(*scalar.clamp(q[0], q[1])) else -d]
        for zone in world.zones:
            row.append(
                _dome_distance(zone, q) if isinstance(zone, Dome) else _cylinder_distance(zone, q)
            )
        out.append(row)
    return np.array(out)


# -- the measurement -----------------------------------------------------------------------------


def _points(world, n, seed=0):
    rng = np.random.default_rng(seed)
    b = world.box
    xy = np.stack([rng.uniform(*b.x, n), rng.uniform(*b.y, n)], axis=-1)
    ground = world.surface_height(xy)
    return np.concatenate([xy, rng.uniform(ground, np.maximum(ground, b.z[1]))[:, None]], axis=-1)


def _timed(fn):
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w, time.process_time() - c


def _accuracy(world, n=2000, sub=8):
    """Terrain distance minus a brute force over the surface sampled ``sub`` times per cell
    (which is never nearer than the truth): the largest excess is our error bound."""
    from scipy.spatial import cKDTree

    s = world.surface
    xf = np.linspace(s.x[0], s.x[-1], (s.x.size - 1) * sub + 1)
    yf = np.linspace(s.y[0], s.y[-1], (s.y.size - 1) * sub + 1)
    gx, gy = np.meshgrid(xf, yf)
    tree = cKDTree(np.stack([gx.ravel(), gy.ravel(), s.height(np.stack([gx, gy], -1)).ravel()], -1))
    q = _points(world, n, seed=2)
    q[:, 2] = world.surface_height(q[:, :2]) + np.random.default_rng(3).uniform(1.0, 1000.0, n)
    _, dist, _ = world.terrain_nearest(q)
    brute, _ = tree.query(q)
    excess = dist - brute
    tol = np.maximum(0.5, 1e-3 * brute)
    return {
        "points": n,
        "above_surface_m": [1.0, 1000.0],
        "brute_samples": int(tree.n),
        "max_excess_m": round(float(excess.max()), 4),
        "p99_excess_m": round(float(np.percentile(excess, 99)), 4),
        "within_tolerance": bool(np.all(excess <= tol)),
    }


def bench(path=DEFAULT, *, points=100_000, loop_points=300, accuracy=True, repeats=3):
    from harness.setup import load_setup

    # the one loader checks the scenario and builds its world (no airframe: no MuJoCo)
    setup, load_wall, _ = _timed(lambda: load_setup(path, airframe=False))
    scenario, world = setup.scenario, setup.world
    _, _, table_cpu = _timed(lambda: world.nearest(np.asarray(scenario.starts)))
    k = world.n_obstacles
    q = _points(world, points)
    ql = q[:loop_points]
    scalar = _Scalar(world._search)
    q5 = q[:5]
    best = {"vec": (np.inf, np.inf), "loop": (np.inf, np.inf), "five": (np.inf, np.inf)}
    for _ in range(repeats):  # alternate, so that both see the same machine load
        near, w, c = _timed(lambda: world.nearest(q))
        best["vec"] = (min(best["vec"][0], w), min(best["vec"][1], c))
        ref, w, c = _timed(lambda: _loop(world, scalar, ql))
        best["loop"] = (min(best["loop"][0], w), min(best["loop"][1], c))
        _, w, c = _timed(lambda: [world.nearest(q5) for _ in range(200)])
        best["five"] = (min(best["five"][0], w / 200), min(best["five"][1], c / 200))
    diff = float(np.abs(near.distance[:, :loop_points].T - ref).max())
    vec_rate = points * k / best["vec"][1]
    loop_rate = loop_points * k / best["loop"][1]
    out = {
        "scenario": scenario.name,
        "grid": list(world.surface.shape),
        "obstacles": k,
        "load_scenario_s": round(load_wall, 3),
        "search_table_s": round(table_cpu, 3),
        "points": points,
        "loop_points": loop_points,
        "vectorised_queries_per_s": round(vec_rate),
        "vectorised_wall_queries_per_s": round(points * k / best["vec"][0]),
        "loop_queries_per_s": round(loop_rate),
        "ratio": round(vec_rate / loop_rate, 1),
        "loop_max_abs_difference_m": diff,
        "batch5_call_us": round(best["five"][1] * 1e6, 1),
        "target_queries_per_s": 1_000_000,
        "load_average": [round(v, 2) for v in os.getloadavg()],
    }
    if accuracy:
        out["accuracy"] = _accuracy(world)
    return out


def measure(quick: bool = False) -> dict:
    """For ``uavform bench``: the complex scenario; ``quick`` uses fewer points and skips the
    brute-force accuracy check."""
    if quick:
        return bench(points=20_000, loop_points=100, accuracy=False, repeats=2)
    return bench()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", type=Path, default=DEFAULT)
    parser.add_argument("--points", type=int, default=100_000)
    parser.add_argument("--loop-points", type=int, default=300)
    parser.add_argument("--quick", action="store_true", help="no brute-force accuracy check")
    parser.add_argument("--json", type=Path, default=None, help="also write the result here")
    args = parser.parse_args(argv)
    r = bench(
        args.scenario, points=args.points, loop_points=args.loop_points, accuracy=not args.quick
    )
    print(f"{r['scenario']}: grid {r['grid'][1]} x {r['grid'][0]}, K = {r['obstacles']} obstacles")
    print(
        f"  scenario and world loaded in {r['load_scenario_s']:.3f} s, "
        f"search table built in {r['search_table_s']:.3f} s (cpu)"
    )
    print(f"  vectorised: {r['vectorised_queries_per_s']:>12,} point-obstacle queries/s (cpu)")
    print(f"  loop:       {r['loop_queries_per_s']:>12,} point-obstacle queries/s (cpu)")
    print(
        f"  ratio {r['ratio']:.0f} x; loop vs vectorised max |difference| {r['loop_max_abs_difference_m']:.2e} m"
    )
    print(f"  5 points per call: {r['batch5_call_us']:.0f} us; load average {r['load_average']}")
    if "accuracy" in r:
        a = r["accuracy"]
        print(
            f"  accuracy vs brute force ({a['brute_samples']:,} samples, {a['points']} points): "
            f"max excess {a['max_excess_m']} m, p99 {a['p99_excess_m']} m, within tolerance: {a['within_tolerance']}"
        )
    if args.json:
        import json

        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"terrain": r}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

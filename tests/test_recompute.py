"""metrics.json recomputed from the run's files alone, by formulas written out here.

The checks import nothing of scoring or terrain (only the fixtures run the pipeline's stages):
they read scenario.json, terrain.npz, plan.npz and flight.npz as a user would, rebuild the rigid
Eq. 8 slots, the geometric exclusions, the forming test, the per-wingman quantiles, the excused
shares, the closest approaches, the shape error, the tracking error (a wreck counts), clearance,
zone penetration, the arrival and the stall, and compare with what the run wrote, to 1e-6
relative. One run is the small one with its plan frozen from 150 s on (a stall), its
flight's wingman2 crashed at 200 s, its wreck on the ground (a crash), and the obstacle
exclusion radius widened to 120 m (excused steps over the peaks).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from harness import pipeline
from harness.run_folder import RunFolder

ROOT = Path(__file__).parents[1]
TOL = 1e-6  # relative
STOP, CRASH = 150.0, 200.0  # s, the edited small run: the plan frozen, wingman2 down
EXCUSE = 120.0  # m, the edited run's excuse_obstacle: the steps over the peaks are excused
_RUNS: dict = {}  # scenario name -> (setup, plan, flight), made once a module


def _made(name):
    if name not in _RUNS:
        setup = pipeline.prepare(ROOT / "scenarios" / f"{name}.toml")
        plan = pipeline.plan(setup)
        _RUNS[name] = setup, plan, pipeline.fly(setup, plan)
    return _RUNS[name]


def _stalled_and_crashed(setup, plan, flight):
    """The small run's plan held still from STOP on, and wingman2 down at CRASH: its logged
    samples from then on its wreck, on the ground below where it was."""
    p, v, a = plan.p.copy(), plan.v.copy(), plan.a.copy()
    k = int(np.searchsorted(plan.t, STOP))
    p[:, k:] = p[:, k : k + 1]
    v[:, k:] = a[:, k:] = 0.0
    fp = flight.p.copy()
    m = int(np.searchsorted(flight.t, CRASH))
    wreck = fp[2, m].copy()
    wreck[2] -= float(setup.world.height_above_surface(wreck[None])[0])
    fp[2, m:] = wreck
    crash = np.array([np.nan, np.nan, flight.t[m]])
    reason = ("", "", "terrain contact")
    return (dataclasses.replace(plan, p=p, v=v, a=a),
            dataclasses.replace(flight, p=fp, crash_time=crash, crash_reason=reason))  # fmt: skip


@pytest.fixture(
    scope="module",
    params=[
        "small",
        "small_stalled_crashed",
        pytest.param("simple", marks=pytest.mark.slow),
        pytest.param("complex", marks=pytest.mark.slow),
    ],
)
def run_dir(request, tmp_path_factory):
    """A run's folder written stage by stage: the world, the plan, the flight, the scores."""
    edited = request.param == "small_stalled_crashed"
    setup, plan, flight = _made("small" if edited else request.param)
    if edited:
        plan, flight = _stalled_and_crashed(setup, plan, flight)
        wide = dataclasses.replace(setup.scenario.bounds, excuse_obstacle=EXCUSE)
        setup = setup.with_scenario(dataclasses.replace(setup.scenario, bounds=wide))
    folder = RunFolder(tmp_path_factory.mktemp(request.param))
    pipeline.world(setup, folder)
    folder.write_plan(plan)
    folder.write_flight(flight)
    pipeline.score(setup, plan, flight, folder)
    return folder.path


def files(run_dir):
    sc = json.loads((run_dir / RunFolder.SCENARIO).read_text())
    grid = dict(np.load(run_dir / RunFolder.TERRAIN))
    plan = dict(np.load(run_dir / RunFolder.PLAN))
    flight = dict(np.load(run_dir / RunFolder.FLIGHT))
    m = json.loads((run_dir / RunFolder.METRICS).read_text())
    return sc, grid, plan, flight, m


def bilinear(grid, x, y):
    gx, gy, z = grid["x"], grid["y"], grid["z"]
    fx = np.clip((x - gx[0]) / (gx[1] - gx[0]), 0, len(gx) - 1)
    fy = np.clip((y - gy[0]) / (gy[1] - gy[0]), 0, len(gy) - 1)
    i = np.minimum(fx.astype(int), len(gx) - 2)
    j = np.minimum(fy.astype(int), len(gy) - 2)
    u, v = fx - i, fy - j
    return (
        z[j, i] * (1 - u) * (1 - v)
        + z[j, i + 1] * u * (1 - v)
        + z[j + 1, i] * (1 - u) * v
        + z[j + 1, i + 1] * u * v
    )


def zone_distance(zone, grid, q):
    """Signed Euclidean distance to a dome or cylinder (negative inside)."""
    cx, cy = zone["center"]
    r = zone["radius"]
    rho = np.hypot(q[..., 0] - cx, q[..., 1] - cy)
    if zone["kind"] == "weather":
        z0, z1 = zone["z"]
        dr, dz = rho - r, np.maximum(z0 - q[..., 2], q[..., 2] - z1)
        inside = (dr <= 0) & (dz <= 0)
        return np.where(inside, np.maximum(dr, dz), np.hypot(np.maximum(dr, 0), np.maximum(dz, 0)))
    base = float(bilinear(grid, np.array(cx), np.array(cy)))
    h = q[..., 2] - base
    ball = np.sqrt(rho**2 + h**2)
    below = np.where(rho <= r, -h, np.hypot(rho - r, h))
    inside = (h >= 0) & (ball <= r)
    return np.where(h >= 0, np.where(inside, -np.minimum(r - ball, h), ball - r), below)


def slots_of(formation, w):
    if formation["shape"] == "custom":
        return np.array(formation["slots"], float)
    half = math.radians(formation["angle_deg"]) / 2
    out = []
    for m in range(1, w + 1):
        along = math.ceil(m / 2) * formation["spacing"]
        side = -1.0 if m % 2 else 1.0
        out.append([-along * math.cos(half), side * along * math.sin(half), 0.0])
    return np.array(out)


def frames(v, start, target):
    d, out = np.asarray(target, float) - start, []
    d = d / np.linalg.norm(d)
    for vk in v:
        s = np.linalg.norm(vk)
        if s >= 1.0:
            d = vk / s
        psi, th = math.atan2(d[1], d[0]), math.atan2(d[2], math.hypot(d[0], d[1]))
        out.append(
            np.array(
                [
                    [math.cos(th) * math.cos(psi), -math.sin(psi), -math.sin(th) * math.cos(psi)],
                    [math.cos(th) * math.sin(psi), math.cos(psi), -math.sin(th) * math.sin(psi)],
                    [math.sin(th), 0.0, math.cos(th)],
                ]
            )
        )
    return np.array(out)


def judge(sc, grid, t, p, rot, live=None, broken=None):
    """Per wingman: formed time, first scored index, excused (N,), scored values, closest.

    live: what the exclusions see (the flight's: NaN after a crash); broken (W, N): from a
    crash on (the wingman's or the leader's), never excused, never forming."""
    b, w = sc["bounds"], len(p) - 1
    live = p if live is None else live
    broken = np.zeros((w, len(t)), bool) if broken is None else broken
    slots = p[0][None] + np.einsum("nij,wj->wni", rot, slots_of(sc["formation"], w))
    dist = np.linalg.norm(p[1:] - slots, axis=-1)
    floor = sc["terrain"]["clearance"]
    sep = sc["limits"]["separation"]
    uav_r = b["excuse_uav"] if b["excuse_uav"] is not None else 2 * sep
    obstacle_r = b["excuse_obstacle"] if b["excuse_obstacle"] is not None else 4 * sep

    def near(q, i):
        qq = np.nan_to_num(q)
        e = qq[..., 2] - bilinear(grid, qq[..., 0], qq[..., 1]) - floor < obstacle_r
        for z in sc["zones"]:
            e |= zone_distance(z, grid, qq) < obstacle_r
        for j in range(len(p)):
            if j != i:
                d = np.linalg.norm(live[j] - q, axis=-1)
                e |= np.where(np.isnan(d), False, d < uav_r)
        return e

    lo = np.array([sc["world"][k][0] for k in "xyz"])
    hi = np.array([sc["world"][k][1] for k in "xyz"])
    rows = []
    for i in range(1, len(p)):
        excused = near(slots[i - 1], i) | near(live[i], i)
        excused |= np.any((slots[i - 1] < lo) | (slots[i - 1] > hi), axis=-1)
        excused &= ~broken[i - 1]
        d = dist[i - 1]
        within = (d <= b["formed_within"]) & ~broken[i - 1]
        formed, first = None, len(t)
        for a in range(len(t)):  # the slow loop: first a from which it stays within for the hold
            if not within[a]:
                continue
            k = a
            while k + 1 < len(t) and within[k + 1]:
                k += 1
            if t[k] - t[a] >= b["formed_hold"] - 1e-9:
                formed = t[a]
                first = next(n for n in range(len(t)) if t[n] >= t[a] + b["formed_hold"] - 1e-9)
                break
        scored = np.zeros(len(t), bool)
        scored[first:] = True
        scored &= ~excused & np.isfinite(d)
        free = [n for n in range(len(t)) if not excused[n] and np.isfinite(d[n])]
        near_n = min(free, key=lambda n: (d[n], n)) if free else None
        rows.append({"formed": formed, "first": first, "excused": excused, "values": d[scored],
                     "closest": None if near_n is None else (d[near_n], t[near_n]),
                     "distance": d})  # fmt: skip
    return rows


def shape_max(p, rows, offsets):
    if any(r["formed"] is None for r in rows):
        return None
    design = np.vstack([np.zeros(3), offsets])
    design = design - design.mean(0)
    worst = 0.0
    for k in range(max(r["first"] for r in rows), p.shape[1]):
        x = p[:, k] - p[:, k].mean(0)
        u, _, vt = np.linalg.svd(design.T @ x)
        dd = np.sign(np.linalg.det(vt.T @ u.T))
        rot = vt.T @ np.diag([1, 1, dd]) @ u.T
        worst = max(worst, float(np.sqrt(np.mean(np.sum((x - design @ rot.T) ** 2, axis=1)))))
    return worst


def check(m, key, want):
    got = m[key]
    if want is None:
        assert got is None, key
    elif isinstance(want, str):
        assert got == want, key
    else:
        assert got == pytest.approx(want, rel=TOL, abs=1e-12), key


def p95(x):
    """The 95th percentile, linear between the order statistics (numpy's default), by hand."""
    x = np.sort(x)
    r = 0.95 * (len(x) - 1)
    lo = math.floor(r)
    return float(x[lo] + (r - lo) * (x[min(lo + 1, len(x) - 1)] - x[lo]))


def rms(x):
    return math.sqrt(float(np.mean(x**2)))


def judged(sc, grid, plan, flight):
    """(planned rows, flown rows, flown positions): the flight's crashed UAVs as logged (their
    wrecks), live positions NaN after a crash for the exclusions."""
    start, target = np.array(sc["uav"][0]["start"]), np.array(sc["target"]["position"])
    # the leader's velocity from its saved positions (central differences), not the plan's `v`
    v_lead = np.gradient(plan["p"][0], plan["t"], axis=0)
    rows = judge(sc, grid, plan["t"], plan["p"], frames(v_lead, start, target))
    ft, fp = flight["t"], flight["p"]
    live = fp.copy()
    down = np.zeros((len(fp), len(ft)), bool)
    for i, c in enumerate(flight["crash_time"]):
        if not np.isnan(c):
            live[i, ft > c] = np.nan
            down[i] = ft >= c - 1e-9
    v = np.stack([np.interp(ft, plan["t"], v_lead[:, a]) for a in range(3)], -1)
    broken = down[1:] | down[0][None]
    frows = judge(sc, grid, ft, fp, frames(v, start, target), live=live, broken=broken)
    return rows, frows, live


def check_wingman(per, prefix, r, t0):
    vals = r["values"]
    check(per, f"{prefix}formation_error_max", vals.max() if vals.size else None)
    check(per, f"{prefix}formation_error_p95", p95(vals) if vals.size else None)
    check(per, f"{prefix}formation_error_rms", rms(vals) if vals.size else None)
    share = None if r["formed"] is None else float(np.mean(r["excused"][r["first"] :]))
    check(per, f"{prefix}formation_excused_share", share)
    check(per, f"{prefix}formation_time", None if r["formed"] is None else r["formed"] - t0)
    got = per[f"{prefix}formation_closest"]
    if r["closest"] is None:
        assert got is None
    else:
        assert [got["distance"], got["time"]] == pytest.approx(list(r["closest"]), rel=TOL)


def check_overall(m, prefix, names, rr):
    for stat, of in (("max", np.max), ("p95", p95), ("rms", rms)):
        own = [(float(of(r["values"])), n) for n, r in zip(names, rr, strict=True)
               if r["values"].size]  # fmt: skip
        worst = max(own, key=lambda x: x[0]) if own else (None, None)  # the first of ties
        check(m, f"{prefix}formation_error_{stat}", worst[0])
        check(m, f"{prefix}formation_error_{stat}_wingman", worst[1])
    pooled = np.concatenate([r["values"] for r in rr])
    check(m, f"{prefix}formation_error_p95_pooled", p95(pooled) if pooled.size else None)
    check(m, f"{prefix}formation_error_rms_pooled", rms(pooled) if pooled.size else None)
    shares = [float(np.mean(r["excused"][r["first"] :])) for r in rr if r["formed"] is not None]
    check(m, f"{prefix}formation_excused_share", max(shares) if shares else None)


def test_the_formation_is_recomputed_from_the_files(run_dir):
    sc, grid, plan, flight, m = files(run_dir)
    names = [str(n) for n in plan["names"]]
    offsets = slots_of(sc["formation"], len(names) - 1)
    rows, frows, _ = judged(sc, grid, plan, flight)
    for prefix, rr, t0 in (("", rows, plan["t"][0]), ("flown_", frows, flight["t"][0])):
        for name, r in zip(names[1:], rr, strict=True):
            check_wingman(m["per_uav"][name], prefix, r, t0)
        check_overall(m, prefix, names[1:], rr)
    check(m, "formation_shape_error_max", shape_max(plan["p"], rows, offsets))
    check(m, "flown_formation_shape_error_max", shape_max(flight["p"], frows, offsets))


def stall_of(sc, plan, rows):
    """The plan's first stall, by a scan over its samples: (time, position, duration) or None."""
    b, t = sc["bounds"], plan["t"]
    big_t, tol_l, tol_w = b["stall_time"], b["arrival_within"], b["formed_within"]
    lead = np.linalg.norm(plan["p"][0] - np.array(sc["target"]["position"]), axis=-1)
    wing = np.array([np.nan_to_num(r["distance"], nan=np.inf) for r in rows]).reshape(-1, len(t))
    best_l = np.minimum.accumulate(lead)
    best_w = np.minimum.accumulate(wing, axis=1)

    def progress(s, k):
        fell = best_w[:, s] - best_w[:, k]
        fell = np.where(np.isnan(fell), 0.0, fell)  # inf - inf: never a position, no progress
        return best_l[s] - best_l[k] >= tol_l or bool(np.any(fell >= tol_w))

    for s in range(len(t)):
        ends = np.flatnonzero(t >= t[s] + big_t - 1e-9)
        if not ends.size:
            return None
        e = ends[0]
        if np.any(lead[s : e + 1] <= tol_l) or progress(s, e):
            continue
        k = next((k for k in range(e + 1, len(t)) if progress(s, k) or lead[k] <= tol_l),
                 len(t) - 1)  # fmt: skip
        return t[s], plan["p"][0, s], t[k] - t[s]
    return None


def test_tracking_and_the_stall_are_recomputed_from_the_files(run_dir):
    sc, grid, plan, flight, m = files(run_dir)
    err = np.linalg.norm(flight["p"] - flight["ref_p"], axis=-1)  # a wreck counts
    check(m, "tracking_error_max", float(err[np.isfinite(err)].max()))
    check(m, "tracking_error_rms", rms(err[np.isfinite(err)]))
    for i, name in enumerate(str(n) for n in plan["names"]):
        mine = err[i][np.isfinite(err[i])]
        check(m["per_uav"][name], "tracking_error_max", float(mine.max()))
        check(m["per_uav"][name], "tracking_error_rms", rms(mine))
    rows, _, _ = judged(sc, grid, plan, flight)
    want = stall_of(sc, plan, rows)
    row = next(r for r in m["bounds"] if r["name"] == "stalled")
    if want is None:
        assert m["stalled_at"] is None and row["pass"] and row["value"] is None
    else:
        got = m["stalled_at"]
        assert got["time"] == pytest.approx(want[0], rel=TOL)
        assert got["position"] == pytest.approx(list(want[1]), rel=TOL)
        assert got["duration"] == pytest.approx(want[2], rel=TOL)
        assert not row["pass"] and row["value"] == got["time"]
    if "stalled_crashed" in run_dir.name:  # the edited run: all three seen
        assert want is not None and want[0] >= STOP - 1.0
        assert flight["crash_time"][2] >= CRASH
        assert 0.0 < m["formation_excused_share"] < 1.0


def test_safety_and_the_arrival_are_recomputed_from_the_files(run_dir):
    sc, grid, plan, flight, m = files(run_dir)
    _, _, live = judged(sc, grid, plan, flight)
    for prefix, p in (("planned_", plan["p"]), ("flown_", live)):
        q = p.reshape(-1, 3)
        q = q[np.all(np.isfinite(q), axis=1)]
        check(
            m, f"{prefix}min_clearance", float((q[:, 2] - bilinear(grid, q[:, 0], q[:, 1])).min())
        )
        depth = max([0.0] + [float(-zone_distance(z, grid, q).min()) for z in sc["zones"]])
        check(m, f"{prefix}zone_penetration_max", depth)
    target = np.array(sc["target"]["position"])
    check(m, "planned_arrival_error", float(np.linalg.norm(plan["p"][0, -1] - target)))
    assert m["leader_reached"] == (m["planned_arrival_error"] <= sc["bounds"]["arrival_within"])

"""metrics.json recomputed from the run's files alone, by formulas written out here.

The checks import nothing of scoring or terrain (only the fixture runs the pipeline's stages):
they read scenario.json, terrain.npz, plan.npz and flight.npz as a user would, rebuild the rigid
Eq. 8 slots, the geometric exclusions, the forming test, the shape error, clearance, zone
penetration and the arrival, and compare with what the run wrote, to 1e-6 m.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from harness import pipeline
from harness.run_folder import RunFolder

ROOT = Path(__file__).parents[1]
TOL = 1e-6  # m


@pytest.fixture(
    scope="module",
    params=[
        "small",
        pytest.param("simple", marks=pytest.mark.slow),
        pytest.param("complex", marks=pytest.mark.slow),
    ],
)
def run_dir(request, tmp_path_factory):
    """A run's folder written stage by stage: the world, the plan, the flight, the scores."""
    setup = pipeline.prepare(ROOT / "scenarios" / f"{request.param}.toml")
    folder = RunFolder(tmp_path_factory.mktemp(request.param))
    pipeline.world(setup, folder)
    plan = pipeline.plan(setup, folder)
    flight = pipeline.fly(setup, plan, folder)
    pipeline.score(setup, plan, flight, folder)
    return folder.path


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


def judge(sc, grid, t, p, rot):
    b, w = sc["bounds"], len(p) - 1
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
                d = np.linalg.norm(p[j] - q, axis=-1)
                e |= np.where(np.isnan(d), False, d < uav_r)
        return e

    lo = np.array([sc["world"][k][0] for k in "xyz"])
    hi = np.array([sc["world"][k][1] for k in "xyz"])
    rows = []
    for i in range(1, len(p)):
        excused = near(slots[i - 1], i) | near(p[i], i)
        excused |= np.any((slots[i - 1] < lo) | (slots[i - 1] > hi), axis=-1)
        d = dist[i - 1]
        formed, first = None, len(t)
        for a in range(len(t)):  # the slow loop: first a from which it stays within for the hold
            if not d[a] <= b["formed_within"]:
                continue
            k = a
            while k + 1 < len(t) and d[k + 1] <= b["formed_within"]:
                k += 1
            if t[k] - t[a] >= b["formed_hold"] - 1e-9:
                formed = t[a]
                first = next(n for n in range(len(t)) if t[n] >= t[a] + b["formed_hold"] - 1e-9)
                break
        scored = np.zeros(len(t), bool)
        scored[first:] = True
        scored &= ~excused & np.isfinite(d)
        rows.append({"formed": formed, "first": first, "excused": excused, "values": d[scored]})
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
    else:
        assert got == pytest.approx(want, abs=TOL), key


def test_metrics_json_is_recomputed_from_the_files(run_dir):
    sc = json.loads((run_dir / RunFolder.SCENARIO).read_text())
    grid = dict(np.load(run_dir / RunFolder.TERRAIN))
    plan = dict(np.load(run_dir / RunFolder.PLAN))
    flight = dict(np.load(run_dir / RunFolder.FLIGHT))
    m = json.loads((run_dir / RunFolder.METRICS).read_text())
    names = [str(n) for n in plan["names"]]
    start, target = np.array(sc["uav"][0]["start"]), np.array(sc["target"]["position"])
    offsets = slots_of(sc["formation"], len(names) - 1)
    # planned
    # the leader's velocity from its saved positions (central differences), not the plan's `v`
    v_lead = np.gradient(plan["p"][0], plan["t"], axis=0)
    rows = judge(sc, grid, plan["t"], plan["p"], frames(v_lead, start, target))
    # flown: the flown positions (NaN after a crash), the planned leader's frame at log times
    ft, fp = flight["t"], flight["p"].copy()
    for i, c in enumerate(flight["crash_time"]):
        if not np.isnan(c):
            fp[i, ft > c] = np.nan
    v = np.stack([np.interp(ft, plan["t"], v_lead[:, a]) for a in range(3)], -1)
    frows = judge(sc, grid, ft, fp, frames(v, start, target))
    for prefix, rr in (("", rows), ("flown_", frows)):
        for name, r in zip(names[1:], rr, strict=True):
            per = m["per_uav"][name]
            vals = r["values"]
            check(per, f"{prefix}formation_error_max", vals.max() if vals.size else None)
            check(
                per,
                f"{prefix}formation_error_rms",
                math.sqrt(np.mean(vals**2)) if vals.size else None,
            )
            check(per, f"{prefix}formation_excused_share", float(r["excused"].mean()))
            t0 = plan["t"][0] if prefix == "" else ft[0]
            check(per, f"{prefix}formation_time", None if r["formed"] is None else r["formed"] - t0)
        pooled = np.concatenate([r["values"] for r in rr])
        check(m, f"{prefix}formation_error_max", pooled.max() if pooled.size else None)
        check(
            m,
            f"{prefix}formation_error_p95",
            float(np.percentile(pooled, 95)) if pooled.size else None,
        )
    check(m, "formation_shape_error_max", shape_max(plan["p"], rows, offsets))
    check(m, "flown_formation_shape_error_max", shape_max(fp, frows, offsets))
    for prefix, p in (("planned_", plan["p"]), ("flown_", fp)):
        q = p.reshape(-1, 3)
        q = q[np.all(np.isfinite(q), axis=1)]
        check(
            m, f"{prefix}min_clearance", float((q[:, 2] - bilinear(grid, q[:, 0], q[:, 1])).min())
        )
        depth = max([0.0] + [float(-zone_distance(z, grid, q).min()) for z in sc["zones"]])
        check(m, f"{prefix}zone_penetration_max", depth)
    check(m, "planned_arrival_error", float(np.linalg.norm(plan["p"][0, -1] - target)))
    assert m["leader_reached"] == (m["planned_arrival_error"] <= sc["bounds"]["arrival_within"])

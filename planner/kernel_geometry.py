"""The closed forms of the compiled planner step (``planner.kernel``), scalar, for numba.

For one point each: the zones' nearest boundary points (``terrain.zones.Dome.nearest``,
``Cylinder.nearest``) and the dome's radial push; the terrain's bilinear height
(``terrain.heightfield.Heightfield``); the rounded clamps ``soft_floor`` and ``soft_ceiling``;
the guide path's point, tangent and speed cap (its cubic spline evaluated as
``scipy.interpolate.PPoly`` does); the wingmen's targets of ``target_relocation`` without
``fold_arms`` (``band_targets``, Remark 1; ``planner.targets`` for the rationale).

Layouts: a zone is a row [kind (0 dome, 1 cylinder), cx, cy, cz (dome) or z0 (cylinder),
radius, z1 (cylinder)] of ``zones`` (Z, 6) (``terrain.zones.solid_table``); the terrain is a
``terrain.heightfield.SurfaceRecord``; the guide a ``planner.guide.GuideRecord``.
"""

from __future__ import annotations

import math

from numba import njit

from terrain.zones import ON_BOUNDARY

from .kernel_layout import INNER

# m, half-width of the box's rounded clamp in band_targets (soft_ceiling): a target sliding
# into it at the cruise speed of 5 m/s decelerates by at most 0.75 v^2 / w = 3.1 m/s^2 with a
# jerk of at most 1.5 v^3 / w^2 = 5.2 m/s^3 (a plain clip would stop it in one step and the
# wingman would overshoot into the box's wall), while a slot inside the box is moved by about
# 1.5 m at most (the harness excuses only slots outside the box)
BOX_SOFT_WIDTH = 6.0
# m: a target moved by less is not counted as moved: float noise of the placement, and a tenth
# of the 0.1 m of the default settle_tol, so an unmoved wingman's score is unaffected
MOVED_TOL = 0.01
# m, half-width of the rounded corner of soft_floor: a numerical smoothing, not a tuning (the
# distance the targets keep is target_margin). Its curvature 1/(2 SOFT_WIDTH) gives a target
# sliding through the corner at the cruise speed of 5 m/s an acceleration of v^2/(2 w) = 0.6
# m/s^2, small against the limits, so the wingman's feed-forward stays smooth.
SOFT_WIDTH = 20.0


@njit(**INNER)
def zone_nearest(zone, qx, qy, qz, out):
    """The signed distance of (qx, qy, qz) to the zone (a row of ``zones``) and, in out[0:3],
    its outward normal (``Dome.nearest``, ``Cylinder.nearest``); out[3:6] the nearest point."""
    if zone[0] == 0.0:
        return _dome_nearest(zone, qx, qy, qz, out)
    return _cylinder_nearest(zone, qx, qy, qz, out)


@njit(**INNER)
def _dome_nearest(zone, qx, qy, qz, out):
    """``zone_nearest`` of a dome row."""
    r = zone[4]
    cx, cy, cz = zone[1], zone[2], zone[3]
    wx, wy, h = qx - cx, qy - cy, qz - cz
    rho2 = wx * wx + wy * wy
    rho, dist = math.sqrt(rho2), math.sqrt(rho2 + h * h)
    up = h >= 0.0
    on_disc = up and h <= r - dist
    sphere = up and not on_disc
    rim = (not up) and rho > r
    k = r / dist if sphere else (r / rho if rim else 1.0)
    px, py = cx + k * wx, cy + k * wy
    pz = cz + (k * h if sphere else 0.0)
    if sphere:
        d = dist - r
    elif rim:
        d = math.sqrt((rho - r) ** 2 + h * h)
    else:
        d = -h
    if abs(d) < ON_BOUNDARY * r:
        if sphere:
            out[0], out[1], out[2] = wx / dist, wy / dist, h / dist
        else:
            out[0], out[1], out[2] = 0.0, 0.0, -1.0
    else:
        out[0], out[1], out[2] = (qx - px) / d, (qy - py) / d, (qz - pz) / d
    out[3], out[4], out[5] = px, py, pz
    return d


@njit(**INNER)
def _cylinder_nearest(zone, qx, qy, qz, out):
    """``zone_nearest`` of a cylinder row."""
    r = zone[4]
    cx, cy, z0, z1 = zone[1], zone[2], zone[3], zone[5]
    mid, half = 0.5 * (z0 + z1), 0.5 * (z1 - z0)
    wx, wy, t = qx - cx, qy - cy, qz - mid
    rho = math.sqrt(wx * wx + wy * wy)
    dr = rho - r
    dz = abs(t) - half
    inside = dr <= 0.0 and dz <= 0.0
    side = (dr >= dz) if inside else (dz <= 0.0)
    cap = (dr < dz) if inside else (dr <= 0.0)
    if cap:
        px, py = cx + wx, cy + wy
    elif rho == 0.0:
        px, py = cx + r, cy
    else:
        k = r / rho
        px, py = cx + k * wx, cy + k * wy
    pz = qz if side else mid + math.copysign(half, t)
    if inside:
        d = max(dr, dz)
    else:
        d = math.sqrt(max(dr, 0.0) ** 2 + max(dz, 0.0) ** 2)
    if abs(d) < ON_BOUNDARY * r:
        if side:
            ex = wx / rho if rho > 0 else 1.0
            ey = wy / rho if rho > 0 else 0.0
            out[0], out[1], out[2] = ex, ey, 0.0
        else:
            out[0], out[1], out[2] = 0.0, 0.0, math.copysign(1.0, t)
    else:
        out[0], out[1], out[2] = (qx - px) / d, (qy - py) / d, (qz - pz) / d
    out[3], out[4], out[5] = px, py, pz
    return d


@njit(**INNER)
def surface_height(surf, x, y):
    """The terrain's bilinear height (m) at (x, y), clamped to the grid (``Heightfield``)."""
    x0, x1, y0, y1, dx, dy = surf.x0, surf.x1, surf.y0, surf.y1, surf.dx, surf.dy
    nx, ny, coef = surf.nx, surf.ny, surf.coef
    tx = (min(max(x, x0), x1) - x0) * (1.0 / dx)
    ty = (min(max(y, y0), y1) - y0) * (1.0 / dy)
    i = min(int(tx), nx - 2)
    j = min(int(ty), ny - 2)
    u, v = tx - i, ty - j
    k = j * (nx - 1) + i
    return coef[0, k] + coef[1, k] * u + (coef[2, k] + coef[3, k] * u) * v


@njit(**INNER)
def soft_floor(x, floor, width):
    """max(x, floor) with its corner rounded over floor +- width (C1: a quadratic blend):
    x for x >= floor + width, floor for x <= floor - width."""
    d = x - floor
    if d >= width:
        return x
    if d <= -width:
        return floor
    return floor + (d + width) ** 2 / (4.0 * width)


@njit(**INNER)
def soft_ceiling(x, ceiling, width):
    """min(x, ceiling) with its corner rounded over ceiling +- width, C2: x below
    ceiling - width, ceiling above ceiling + width, and between them x0 + 2 w g(t) with
    x0 = ceiling - w, t = (x - x0) / (2 w), g(t) = t - t^3 + t^4 / 2, whose slope falls from 1
    to 0 along a smoothstep. A target following a slot at speed v through it decelerates by at
    most 0.75 v^2 / w, that deceleration itself ramping in and out (its jerk at most
    1.5 v^3 / w^2), so a jerk-bounded wingman can follow it without overshooting."""
    x0 = ceiling - width
    if x <= x0:
        return x
    t = min(max((x - x0) / (2.0 * width), 0.0), 1.0)
    return x0 + 2.0 * width * (t - t**3 + 0.5 * t**4)


@njit(**INNER)
def guide_at(guide, s, out):
    """The guide path at arc length s (``planner.guide.GuideRecord``): the point in out[0:3],
    the unit tangent in out[3:6]; returns the speed cap m/s. The point is the cubic spline of
    the samples when the guide has one (else the polyline), evaluated as scipy's PPoly does."""
    gs, gc, gcap, gtan, gpts = guide.s, guide.coef, guide.cap, guide.tangent, guide.points
    m = gs.shape[0]
    length = gs[m - 1]
    s = min(max(s, 0.0), length)
    lo, hi = 0, m  # searchsorted(gs, s, side="right")
    while lo < hi:
        mid = (lo + hi) // 2
        if gs[mid] <= s:
            lo = mid + 1
        else:
            hi = mid
    i = max(min(lo - 1, m - 2), 0)
    f = (s - gs[i]) / max(gs[i + 1] - gs[i], 1e-12)
    cap = gcap[i] + f * (gcap[i + 1] - gcap[i])
    if not guide.spline:
        for j in range(3):
            out[j] = gpts[i, j] + f * (gpts[i + 1, j] - gpts[i, j])
            out[3 + j] = gtan[i, j]
        return cap
    z = s - gs[i]  # scipy's PPoly: ascending powers, as _ppoly.evaluate_poly1 sums them
    norm2 = 0.0
    for j in range(3):
        val, w = 0.0, 1.0
        for kp in range(4):
            val = val + gc[3 - kp, i, j] * w
            if kp < 3:
                w *= z
        der, w = 0.0, 1.0
        for kp in range(1, 4):
            der = der + gc[3 - kp, i, j] * w * kp
            if kp < 3:
                w *= z
        out[j] = val
        out[3 + j] = der
        norm2 += der * der
    norm = math.sqrt(norm2)
    for j in range(3):
        out[3 + j] = out[3 + j] / norm if norm > 1e-12 else gtan[i, j]
    return cap


@njit(**INNER)
def push_out_of_domes(pts, out, zones, margin):
    """Targets pts (W, 3) into out, pushed radially out of each dome (``Dome.radial``) to a gap
    of ``margin`` with ``soft_floor``; nothing moves while every dome is far."""
    n_w, n_z = pts.shape[0], zones.shape[0]
    clear = True
    for w in range(n_w):
        for j in range(3):
            out[w, j] = pts[w, j]
        for z in range(n_z):
            if zones[z, 0] == 0.0:
                ox, oy, oz = (
                    pts[w, 0] - zones[z, 1],
                    pts[w, 1] - zones[z, 2],
                    pts[w, 2] - zones[z, 3],
                )
                dist = math.sqrt(ox * ox + oy * oy + oz * oz)
                if not dist - zones[z, 4] >= margin + SOFT_WIDTH:
                    clear = False
    if clear:
        return
    for w in range(n_w):
        sx, sy, sz = 0.0, 0.0, 0.0
        for z in range(n_z):
            if zones[z, 0] != 0.0:
                continue
            r = zones[z, 4]
            ox, oy, oz = (
                pts[w, 0] - zones[z, 1],
                pts[w, 1] - zones[z, 2],
                pts[w, 2] - zones[z, 3],
            )
            rho2 = ox * ox + oy * oy
            dist = math.sqrt(rho2 + oz * oz)
            gap = dist - r
            if dist > ON_BOUNDARY * r:
                ux, uy, uz = ox / dist, oy / dist, oz / dist
            else:
                ux, uy, uz = 0.0, 0.0, 1.0
            lift = soft_floor(gap, margin, SOFT_WIDTH) - gap
            sx, sy, sz = sx + lift * ux, sy + lift * uy, sz + lift * uz
        out[w, 0], out[w, 1], out[w, 2] = pts[w, 0] + sx, pts[w, 1] + sy, pts[w, 2] + sz


@njit(**INNER)
def band_targets(raw, out, moved, zones, surf, clearance, band, lo, hi):
    """The targets of ``target_relocation`` without ``[planner] fold_arms``: T*_i raw (W, 3)
    of Eq. 8 moved only where the slot lies within ``band`` m (d_safe) of an obstacle, into
    out (W, 3), and moved (W,) 0/1 where a target differs from its slot by over MOVED_TOL.

    Out of the domes radially, away from the weather cylinders' axes, above the terrain
    (surf, ``terrain.heightfield.SurfaceRecord``), all with ``soft_floor`` to a gap of
    band - SOFT_WIDTH, so a slot farther than ``band`` is not moved at all and a moved target
    returns to its slot as the slot clears; and into the box less ``[planner] box_margin``
    (lo, hi (3,)) with ``soft_ceiling`` of half-width BOX_SOFT_WIDTH. The steps the harness
    excuses (a slot within d_safe of an obstacle, or outside the box) are then the only steps
    where a wingman is steered elsewhere than to its rigid slot.
    """
    n_w = raw.shape[0]
    margin = max(band - SOFT_WIDTH, 0.0)
    n_z = zones.shape[0]
    push_out_of_domes(raw, out, zones, margin)
    for z in range(n_z):  # push_out_of_cylinders, one cylinder after the other
        if zones[z, 0] == 0.0:
            continue
        r = zones[z, 4]
        for w in range(n_w):
            dx, dy = out[w, 0] - zones[z, 1], out[w, 1] - zones[z, 2]
            rho = math.sqrt(dx * dx + dy * dy)
            gap = rho - r
            span = out[w, 2] >= zones[z, 3] and out[w, 2] <= zones[z, 5]
            if span and gap < margin + SOFT_WIDTH:
                if rho > 1e-9:
                    ux, uy = dx / max(rho, 1e-9), dy / max(rho, 1e-9)
                else:
                    ux, uy = 1.0, 0.0
                lift = soft_floor(gap, margin, SOFT_WIDTH) - gap
                out[w, 0] += lift * ux
                out[w, 1] += lift * uy
    low = False  # the terrain: every target re-based when any is near (as numpy does)
    for w in range(n_w):
        moved[w] = surface_height(surf, out[w, 0], out[w, 1]) + clearance + margin
        if out[w, 2] - moved[w] < SOFT_WIDTH:
            low = True
    if low:
        for w in range(n_w):
            ground = moved[w]
            out[w, 2] = ground + soft_floor(out[w, 2] - ground, 0.0, SOFT_WIDTH)
    for w in range(n_w):  # the box (identity where far from it)
        d2 = 0.0
        for j in range(3):
            top = soft_ceiling(out[w, j], hi[j], BOX_SOFT_WIDTH)
            out[w, j] = -soft_ceiling(-top, -lo[j], BOX_SOFT_WIDTH)
            d2 += (out[w, j] - raw[w, j]) ** 2
        moved[w] = 1.0 if math.sqrt(d2) > MOVED_TOL else 0.0

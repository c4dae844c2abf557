"""The closed forms of the compiled planner step (``planner.kernel``), scalar, for numba.

Each function is the numpy path's arithmetic, in its order, for one point: the zones' nearest
boundary points (``terrain.zones.Dome.nearest``, ``Cylinder.nearest``) and the dome's radial
distance (``Dome.radial``); the terrain's bilinear height (``terrain.heightfield.Heightfield``);
the rounded clamps of ``planner.targets`` (``soft_floor``, ``soft_ceiling``); the guide path's
point, tangent and speed cap (``planner.guide.GuidePath.at``, its cubic spline evaluated as
``scipy.interpolate.PPoly`` does); the wingmen's targets of ``targets.band_targets``.

Layouts: a zone is a row [kind (0 dome, 1 cylinder), cx, cy, cz (dome) or z0 (cylinder),
radius, z1 (cylinder)] of ``zones`` (Z, 6); the terrain is ``coef`` (4, (ny-1) (nx-1)), the
flat (a, b, c, e) of ``Heightfield.coefficients``, and its grid [x0, x_last, y0, y_last, dx, dy,
nx, ny] (8,); the guide is its breakpoints s (M,), spline coefficients (4, M-1, 3), speed caps
(M,), sample tangents (M, 3) and points (M, 3).
"""

from __future__ import annotations

import math

from numba import njit

from .kernel_layout import DT, INNER, LEASH, REFACC, SPLINE, THI, TLO, WAIT, WAITLAG

ON_BOUNDARY = 1e-9  # terrain.zones._ON_BOUNDARY
SOFT_WIDTH = 20.0  # planner.targets.SOFT_WIDTH
BOX_SOFT_WIDTH = 6.0  # planner.targets.BOX_SOFT_WIDTH
MOVED_TOL = 0.01  # planner.targets.MOVED_TOL
GOLDEN = 2.399963229728653  # planner.fields._unit_or_default


@njit(**INNER)
def zone_nearest(zone, qx, qy, qz, out):
    """The signed distance of (qx, qy, qz) to the zone (a row of ``zones``) and, in out[0:3],
    its outward normal (``Dome.nearest``, ``Cylinder.nearest``); out[3:6] the nearest point."""
    r = zone[4]
    if zone[0] == 0.0:  # dome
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
    else:  # cylinder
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
def surface_height(coef, grid, x, y):
    """The terrain's bilinear height (m) at (x, y), clamped to the grid (``Heightfield``)."""
    x0, x1, y0, y1, dx, dy = grid[0], grid[1], grid[2], grid[3], grid[4], grid[5]
    nx, ny = int(grid[6]), int(grid[7])
    tx = (min(max(x, x0), x1) - x0) * (1.0 / dx)
    ty = (min(max(y, y0), y1) - y0) * (1.0 / dy)
    i = min(int(tx), nx - 2)
    j = min(int(ty), ny - 2)
    u, v = tx - i, ty - j
    k = j * (nx - 1) + i
    return coef[0, k] + coef[1, k] * u + (coef[2, k] + coef[3, k] * u) * v


@njit(**INNER)
def soft_floor(x, floor, width):
    """``planner.targets.soft_floor`` of a scalar."""
    d = x - floor
    if d >= width:
        return x
    if d <= -width:
        return floor
    return floor + (d + width) ** 2 / (4.0 * width)


@njit(**INNER)
def soft_ceiling(x, ceiling, width):
    """``planner.targets.soft_ceiling`` of a scalar."""
    x0 = ceiling - width
    if x <= x0:
        return x
    t = min(max((x - x0) / (2.0 * width), 0.0), 1.0)
    return x0 + 2.0 * width * (t - t**3 + 0.5 * t**4)


@njit(**INNER)
def guide_at(gs, gc, gcap, gtan, gpts, spline, s, out):
    """``GuidePath.at(s)``: the point in out[0:3], the unit tangent in out[3:6]; returns the
    speed cap m/s. spline: whether the guide has its cubic spline (else the polyline)."""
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
    if not spline:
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
def band_targets(raw, out, moved, zones, coef, grid, clearance, band, prm):
    """``planner.targets.band_targets``: the targets (W, 3) into out, moved (W,) 0/1; the box
    less its margin is prm[TLO:TLO + 3], prm[THI:THI + 3] (``planner.kernel``'s layout)."""
    n_w = raw.shape[0]
    margin = max(band - SOFT_WIDTH, 0.0)
    n_z = zones.shape[0]
    clear = True  # ZoneSolids.push_out_of_domes: nothing moves while every dome is far
    for w in range(n_w):
        for j in range(3):
            out[w, j] = raw[w, j]
        for z in range(n_z):
            if zones[z, 0] == 0.0:
                ox, oy, oz = (
                    raw[w, 0] - zones[z, 1],
                    raw[w, 1] - zones[z, 2],
                    raw[w, 2] - zones[z, 3],
                )
                dist = math.sqrt(ox * ox + oy * oy + oz * oz)
                if not dist - zones[z, 4] >= margin + SOFT_WIDTH:
                    clear = False
    if not clear:
        for w in range(n_w):
            sx, sy, sz = 0.0, 0.0, 0.0
            for z in range(n_z):
                if zones[z, 0] != 0.0:
                    continue
                r = zones[z, 4]
                ox, oy, oz = (
                    raw[w, 0] - zones[z, 1],
                    raw[w, 1] - zones[z, 2],
                    raw[w, 2] - zones[z, 3],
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
            out[w, 0], out[w, 1], out[w, 2] = raw[w, 0] + sx, raw[w, 1] + sy, raw[w, 2] + sz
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
        moved[w] = surface_height(coef, grid, out[w, 0], out[w, 1]) + clearance + margin
        if out[w, 2] - moved[w] < SOFT_WIDTH:
            low = True
    if low:
        for w in range(n_w):
            ground = moved[w]
            out[w, 2] = ground + soft_floor(out[w, 2] - ground, 0.0, SOFT_WIDTH)
    for w in range(n_w):  # the box (identity where far from it)
        d2 = 0.0
        for j in range(3):
            top = soft_ceiling(out[w, j], prm[THI + j], BOX_SOFT_WIDTH)
            out[w, j] = -soft_ceiling(-top, -prm[TLO + j], BOX_SOFT_WIDTH)
            d2 += (out[w, j] - raw[w, j]) ** 2
        moved[w] = 1.0 if math.sqrt(d2) > MOVED_TOL else 0.0


@njit(**INNER)
def advance(prm, p, e, ref, moved, frame, lead, gs, gc, gcap, gtan, gpts, tmp):
    """8. The leader's reference (steering.advance_leader_reference)."""
    n_w = moved.shape[0]
    dt, length = prm[DT], gs[gs.shape[0] - 1]
    lag, err = 0.0, 0.0
    if prm[WAIT] != 0.0:
        fx, fy = math.cos(frame[0]), math.sin(frame[0])
        for w in range(n_w):
            lw = (ref[1 + w, 0] - p[1 + w, 0]) * fx + (ref[1 + w, 1] - p[1 + w, 1]) * fy
            lw = 0.0 if moved[w] != 0.0 else lw + (ref[1 + w, 2] - p[1 + w, 2]) * 0.0
            lag = lw if w == 0 else max(lag, lw)
        err = math.sqrt(e[0, 0] * e[0, 0] + e[0, 1] * e[0, 1] + e[0, 2] * e[0, 2])
    wait = min(1.0, max(0.0, 2.0 - 2.0 * lag / prm[WAITLAG]))
    leash = min(1.0, max(0.0, 2.0 - 2.0 * err / prm[LEASH]))
    s_next = min(lead[0] + lead[1] * dt, length)
    cap_s = guide_at(gs, gc, gcap, gtan, gpts, prm[SPLINE] != 0.0, s_next, tmp)
    speed, dv = lead[1], prm[REFACC] * dt
    speed = min(cap_s, max(speed - dv, min(speed + dv, cap_s * wait * leash)))
    lead[0], lead[1] = s_next, 0.0 if s_next >= length - 1e-9 else speed
    for j in range(6):
        lead[2 + j] = tmp[j]

"""Compiled kernels (numba) of the hot loops; the only module that imports numba (see :mod:`orthorobots.engine`).

Each kernel is the loop form of a numpy reference and is tested against it:

- :func:`pattern_search` is :func:`orthorobots.analysis.squares.pattern_search` (the same shells, windows, probes and
  comparisons, so bit-identical results);
- :func:`section_conditioning` is :func:`orthorobots.robot.ik.section_conditioning` for the closed-form DH backend (the
  same closed forms, evaluated per point; rows whose checks fail are left to the reference, see its docstring).

The kernels are compiled on first use and cached on disk next to this file (numba's ``cache=True``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["chessboard_distance", "pattern_search", "section_best", "section_conditioning", "singular_branches",
           "singular_refine"]

#: numpy's floating-point error model (a division by zero gives inf or NaN, as in the reference), no fast-math.
_jit = numba.njit(cache=True, nogil=True, error_model="numpy")
#: The same, inlined into its callers (the per-point solvers: a call per point is measurable).
_inline = numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")


# -- square search -------------------------------------------------------------------------------------------------
@_jit
def _cut(px, pz, n, cr, cz, inner, outer, out_r, out_z):
    """Copy the points at Chebyshev distance in ``[inner, outer]`` from ``(cr, cz)`` into ``out``; their number."""
    m = 0
    for j in range(n):
        d = max(abs(px[j] - cr), abs(pz[j] - cz))
        if d >= inner and d <= outer:
            out_r[m] = px[j]
            out_z[m] = pz[j]
            m += 1
    return m


@_jit
def _distance(px, pz, n, cr, cz, wall):
    best = np.inf
    for j in range(n):
        d = max(abs(cr - px[j]), abs(cz - pz[j]))
        if d < best:
            best = d
    if wall:
        best = min(best, max(cr, 0.0))
    return best


@_jit
def pattern_search(px, pz, wall, start_r, start_z, step, tol, max_iter, directions):
    """:func:`orthorobots.analysis.squares.pattern_search` on the obstacle points ``(px, pz)``: ``(rho, z,
    half_edge)``."""
    n = len(px)
    win_r, win_z = np.empty(n), np.empty(n)
    loc_r, loc_z = np.empty(n), np.empty(n)
    cr, cz = start_r, start_z
    value = _distance(px, pz, n, cr, cz, wall)
    have_local, m_loc = False, 0
    anchor_r, anchor_z, built = cr, cz, 0.0
    have_window, m_win = False, 0
    win_anchor_r, win_anchor_z, win_step = 0.0, 0.0, 0.0
    k_dir = directions.shape[0]
    for _ in range(max_iter):
        if step < tol:
            break
        if not have_local or max(abs(cr - anchor_r), abs(cz - anchor_z)) + step > built:
            anchor_r, anchor_z, built = cr, cz, 1.5 * step
            if not have_window or max(abs(cr - win_anchor_r), abs(cz - win_anchor_z)) > 4 * win_step:
                win_anchor_r, win_anchor_z, win_step = cr, cz, step
                m_win = _cut(px, pz, n, cr, cz, -np.inf, value + 12 * step, win_r, win_z)
                have_window = True
            m_loc = _cut(win_r, win_z, m_win, cr, cz, value - 1e-12, value + 3.5 * step, loc_r, loc_z)
            have_local = True
        # The reference takes the first probe of largest distance and moves there if that distance exceeds
        # value.  A probe with a point within max(value, best so far) can neither be that probe nor make the move,
        # so its scan stops there; the probe that is taken is scanned whole, so its distance is the reference's.
        best_v, best_r, best_z = -np.inf, 0.0, 0.0
        for k in range(k_dir):
            qr = cr + step * directions[k, 0]
            qz = cz + step * directions[k, 1]
            bound = max(value, best_v)
            v = min(np.inf, max(qr, 0.0)) if wall else np.inf
            if v <= bound:
                continue
            for j in range(m_loc):
                d = max(abs(qr - loc_r[j]), abs(qz - loc_z[j]))
                if d < v:
                    v = d
                    if v <= bound:
                        break
            if v > bound:
                best_v, best_r, best_z = v, qr, qz
        if best_v > value and step < value:
            cr, cz, value = best_r, best_z, best_v
        else:
            step /= 2.0
    return cr, cz, value


@_jit
def chessboard_distance(mask):
    """squares.chessboard_distance: two raster passes of the 8-neighbour distance transform (the grid's outside
    counts as blocked)."""
    rows, cols = mask.shape
    big = rows + cols + 2
    dist = np.zeros((rows, cols), dtype=np.int64)
    for i in range(rows):
        for j in range(cols):
            if not mask[i, j]:
                continue
            d = big
            if i == 0 or j == 0 or i == rows - 1 or j == cols - 1:
                d = 1
            if i > 0:
                d = min(d, dist[i - 1, j] + 1)
                if j > 0:
                    d = min(d, dist[i - 1, j - 1] + 1)
                if j < cols - 1:
                    d = min(d, dist[i - 1, j + 1] + 1)
            if j > 0:
                d = min(d, dist[i, j - 1] + 1)
            dist[i, j] = d
    for i in range(rows - 1, -1, -1):
        for j in range(cols - 1, -1, -1):
            d = dist[i, j]
            if d == 0:
                continue
            if i < rows - 1:
                d = min(d, dist[i + 1, j] + 1)
                if j > 0:
                    d = min(d, dist[i + 1, j - 1] + 1)
                if j < cols - 1:
                    d = min(d, dist[i + 1, j + 1] + 1)
            if j < cols - 1:
                d = min(d, dist[i, j + 1] + 1)
            dist[i, j] = d
    return dist


# -- closed-form IK and k^-1 (orthorobots.robot.trigpoly, orthorobots.robot.ik, orthorobots.robot.conditioning, per  --
ZERO = 1e-13
CIRCLE_TOL2 = 1e-6 ** 2
CHECK_TOL = 1e-10
FK_TOL = 1e-9
TWO_PI = 2.0 * np.pi
SQRT3 = math.sqrt(3.0)


@_jit
def _wrap(t):
    y = t + np.pi
    return y - TWO_PI * np.floor(y / TWO_PI) - np.pi


@_jit
def _value(a0, a1, b1, a2, b2, t):
    c, s = np.cos(t), np.sin(t)
    return a0 + a1 * c + b1 * s + a2 * (2.0 * c * c - 1.0) + b2 * (2.0 * s * c)


@_jit
def _first_order(a0, a1, b1):
    """trigpoly._first_order for one row: two roots (NaN when none), wrapped."""
    amp = np.sqrt(a1 * a1 + b1 * b1)
    ratio = -a0 / amp if amp > 0 else np.inf
    if not abs(ratio) <= 1.0:
        return np.nan, np.nan
    phase = np.arctan2(b1, a1)
    delta = np.arccos(min(max(ratio, -1.0), 1.0))
    return _wrap(phase + delta), _wrap(phase - delta)


@_jit
def _cubic(a, b, c):
    """trigpoly._largest_cubic_root for one row."""
    p = b - a * a / 3.0
    q = 2.0 * a * a * a / 27.0 - a * b / 3.0 + c
    p3 = p / 3.0
    h = q / 2.0
    disc = h * h + p3 * p3 * p3
    if disc > 0:
        sq = np.sqrt(disc)
        u = np.cbrt(-q / 2.0 - (sq if q >= 0 else -sq))
        m = (u - (p / (3.0 * u) if u != 0 else 0.0)) - a / 3.0
    else:
        neg = min(p, 0.0)
        amp = 2.0 * np.sqrt(-neg / 3.0)
        arg = (3.0 * q / (2.0 * neg) if neg < 0 else 0.0) * np.sqrt(-3.0 / (neg if neg < 0 else -1.0))
        m = amp * np.cos(np.arccos(min(max(arg, -1.0), 1.0)) / 3.0) - a / 3.0
    for _ in range(2):
        value = ((m + a) * m + b) * m + c
        slope = (3.0 * m + 2.0 * a) * m + b
        if abs(slope) > 1e-300:
            m = m - value / slope
    return m


@_jit
def _quadratic(b, c, tol, out, k):
    """trigpoly._quadratic_roots for one row, into ``out[k], out[k + 1]``."""
    disc = b * b - 4.0 * c
    if disc < 0 and disc >= -tol:
        disc = 0.0
    sq = np.sqrt(disc) if disc >= 0 else np.nan
    first = (-b - (sq if b >= 0 else -sq)) / 2.0
    out[k] = first
    out[k + 1] = c / first if first != 0 else -b / 2.0


@_jit
def _general(a0, a1, b1, a2, b2, probes, probe_c, probe_s, phases, t):
    """trigpoly._closed_form_roots and one guarded Newton step for one unit row, into ``t[0:4]``; True when the
    row fails the checks (then the reference must solve it)."""
    best, index = -1.0, 0
    for k in range(8):
        c, s = probe_c[k], probe_s[k]
        v = abs(a0 + a1 * c + b1 * s + a2 * (2.0 * c * c - 1.0) + b2 * (2.0 * s * c))
        if v > best:
            best, index = v, k
    phi = probes[index] - np.pi
    cp, sp, c2p, s2p = phases[index, 0], phases[index, 1], phases[index, 2], phases[index, 3]
    ra1, rb1 = a1 * cp + b1 * sp, b1 * cp - a1 * sp
    ra2, rb2 = a2 * c2p + b2 * s2p, b2 * c2p - a2 * s2p
    lead = a0 - ra1 + ra2
    if lead == 0:
        return True
    e3, e2, e1, e0 = ((2 * rb1 - 4 * rb2) / lead, (2 * a0 - 6 * ra2) / lead, (2 * rb1 + 4 * rb2) / lead,
                      (a0 + ra1 + ra2) / lead)
    shift = e3 / 4.0
    p = e2 - 6.0 * shift * shift
    shift2 = shift * shift
    q = e1 - 2.0 * e2 * shift + 8.0 * shift2 * shift
    r = e0 - e1 * shift + e2 * shift2 - 3.0 * shift2 * shift2
    m = _cubic(p, p * p / 4.0 - r, -q * q / 8.0)
    if m < 0:
        m = 0.0
    if not np.isfinite(m):
        return True
    s = np.sqrt(2.0 * m)
    q_s = q / s if s > 0 else 0.0
    alpha, beta = p / 2.0 + m + q_s / 2.0, p / 2.0 + m - q_s / 2.0
    size = 1.0 + abs(p) + abs(q) + abs(r)
    w = abs(s) / 2.0 + abs(shift)
    spread = 1.0 + w * w
    near = CIRCLE_TOL2 * spread * spread
    _quadratic(-s, alpha, near, t, 0)
    _quadratic(s, beta, near, t, 2)
    if abs(alpha * beta - r) > CHECK_TOL * size * (1.0 + m) * (1.0 + m):
        return True
    values, slopes = np.empty(4), np.empty(4)
    for k in range(4):  # the residual check; cos and sin of each root computed once, for it and for Newton's step
        t[k] = phi + 2.0 * np.arctan(t[k] - shift)
        c, sn = np.cos(t[k]), np.sin(t[k])
        c2, s2 = 2.0 * c * c - 1.0, 2.0 * sn * c
        values[k] = a0 + a1 * c + b1 * sn + a2 * c2 + b2 * s2
        slopes[k] = -a1 * sn + b1 * c - 2 * a2 * s2 + 2 * b2 * c2
        if abs(values[k]) > CHECK_TOL * 16:
            return True
    for k in range(4):  # one guarded Newton step
        if np.isnan(t[k]):
            continue
        value, slope = values[k], slopes[k]
        step = value / slope if abs(slope) > 1e-300 else 0.0
        moved = t[k] - min(max(step, -1e-3), 1e-3)
        if abs(_value(a0, a1, b1, a2, b2, moved)) < abs(value):
            t[k] = moved
    return False


@_jit
def _roots(g0, g1, g2, g3, g4, probes, probe_c, probe_s, phases, t):
    """trigpoly.trig_roots for one row into ``t[0:4]`` (sorted, NaN last); True when the reference must solve it."""
    for k in range(4):
        t[k] = np.nan
    scale = max(abs(g0), abs(g1), abs(g2), abs(g3), abs(g4))
    if scale == 0:
        return False
    a0, a1, b1, a2, b2 = g0 / scale, g1 / scale, g2 / scale, g3 / scale, g4 / scale
    deg2 = np.sqrt(a2 * a2 + b2 * b2) > ZERO
    deg1 = np.sqrt(a1 * a1 + b1 * b1) > ZERO
    if not deg2:
        if not deg1 and abs(a0) <= ZERO:
            return False  # identically zero: no isolated roots
        t[0], t[1] = _first_order(a0, a1, b1)
    elif not deg1:
        h0, h1 = _first_order(a0, a2, b2)
        t[0], t[1], t[2], t[3] = _wrap(h0 / 2.0), _wrap(h1 / 2.0), _wrap(h0 / 2.0 + np.pi), _wrap(h1 / 2.0 + np.pi)
    else:
        if _general(a0, a1, b1, a2, b2, probes, probe_c, probe_s, phases, t):
            return True
        for k in range(4):
            t[k] = _wrap(t[k])
    for i, j in ((0, 1), (2, 3), (0, 2), (1, 3), (1, 2)):  # sort, NaN last
        x = np.inf if np.isnan(t[i]) else t[i]
        y = np.inf if np.isnan(t[j]) else t[j]
        t[i], t[j] = min(x, y), max(x, y)
    for k in range(4):
        if np.isinf(t[k]):
            t[k] = np.nan
    return False


@_jit
def _inverse_condition(a11, a22, a33, a12, a13, a23, det_j):
    """conditioning.gram_inverse_condition for one matrix."""
    q = (a11 + a22 + a33) / 3.0
    p1 = a12 * a12 + a13 * a13 + a23 * a23
    p2 = (a11 - q) * (a11 - q) + (a22 - q) * (a22 - q) + (a33 - q) * (a33 - q) + 2.0 * p1
    p = np.sqrt(p2 / 6.0)
    if p > 0:
        b11, b22, b33 = (a11 - q) / p, (a22 - q) / p, (a33 - q) / p
        b12, b13, b23 = a12 / p, a13 / p, a23 / p
        det_b = b11 * (b22 * b33 - b23 * b23) - b12 * (b12 * b33 - b23 * b13) + b13 * (b12 * b23 - b22 * b13)
        phi = np.arccos(min(max(det_b / 2.0, -1.0), 1.0)) / 3.0
        cos_phi = np.cos(phi)
        sin_phi = np.sqrt(max(1.0 - cos_phi * cos_phi, 0.0))
        lam1 = q + 2.0 * p * cos_phi
        lam3_direct = q - p * (cos_phi + SQRT3 * sin_phi)
    else:
        lam1, lam3_direct = q, q
    lam2 = max(3.0 * q - lam1 - lam3_direct, 0.0)
    denom = lam1 * lam2
    lam3 = det_j * det_j / denom if denom > 0 else max(lam3_direct, 0.0)
    lam3 = min(lam3, lam2)
    top = np.sqrt(max(lam1, 0.0))
    return np.sqrt(lam3) / top if top > 0 else 0.0


@_inline
def _point(d2, d3, r2, r3, d4, scale, rr, zz, probes, probe_c, probe_s, phases, angles, roots, slot_t3, slot_x,
           t2_out, t3_out, k_out, i):
    """ik.section_conditioning at one point into row ``i`` of ``t2_out, t3_out, k_out`` (valid solutions first;
    the angles only when ``angles``): the number of solutions, or -1 when the reference must solve the point."""
    k0 = rr * rr + zz * zz - d2 * d2 - r3 * r3 - d3 * d3 - d4 * d4 - r2 * r2
    if d2 == 0.0:
        bad = _roots(k0, -2 * d4 * d3, -2 * d4 * r2, 0.0, 0.0, probes, probe_c, probe_s, phases, roots)
    else:
        bad = _roots(k0 * k0 + 2 * d4 * d4 * (d3 * d3 + r2 * r2) - 4 * d2 * d2 * (d3 * d3 + d4 * d4 / 2 + r3 * r3
                                                                                  - zz * zz),
                     -4 * k0 * d4 * d3 - 8 * d2 * d2 * d3 * d4,
                     -4 * k0 * d4 * r2,
                     2 * d4 * d4 * (d3 * d3 - r2 * r2) - 2 * d2 * d2 * d4 * d4,
                     4 * d4 * d4 * d3 * r2, probes, probe_c, probe_s, phases, roots)
    if bad:
        return -1
    if d2 == 0.0:  # slots [+X of root 0, +X of root 1, -X of root 0, -X of root 1]
        for k in range(2):
            u = d3 + d4 * np.cos(roots[k])
            radicand = u * u + r3 * r3 - zz * zz
            root = np.sqrt(max(radicand, 0.0)) if radicand >= -1e-12 * scale * scale else np.nan
            slot_t3[k], slot_t3[k + 2] = roots[k], roots[k]
            slot_x[k], slot_x[k + 2] = root, -root
    else:
        for k in range(4):
            slot_t3[k] = roots[k]
    fk_tol = FK_TOL * max(scale, 1.0)
    m = 0
    for k in range(4):
        t3 = slot_t3[k]
        if not np.isfinite(t3):  # an empty slot: not a solution
            continue
        c3, s3 = np.cos(t3), np.sin(t3)
        u = d3 + d4 * c3
        if d2 == 0.0:
            big_x = slot_x[k]
        else:
            big_x = (k0 - 2 * d4 * (d3 * c3 + r2 * s3)) / (2 * d2)
        norm = u * u + r3 * r3
        good = norm > 1e-24 * scale * scale
        safe = norm if good else 1.0
        c2 = (u * big_x + r3 * zz) / safe
        s2 = (r3 * big_x - u * zz) / safe
        # theta2 = arctan2(s2, c2) is finite exactly when neither is NaN (the reference's validity test)
        if not good or np.isnan(c2) or np.isnan(s2):
            continue
        t2 = np.arctan2(s2, c2) if angles else 0.0
        length = np.sqrt(c2 * c2 + s2 * s2)
        if not length > 0:
            length = 1.0
        c2, s2 = c2 / length, s2 / length
        x = d2 + c2 * u + r3 * s2
        y = r2 + d4 * s3
        zc = r3 * c2 - s2 * u
        dr, dz = np.sqrt(x * x + y * y) - rr, zc - zz
        miss = np.sqrt(dr * dr + dz * dz)
        if not miss <= fk_tol:
            continue
        det = -d4 * ((c3 * r2 - d3 * s3) * (x - d2) - d2 * s3 * u)
        if angles:
            t2_out[i, m], t3_out[i, m] = t2, t3
        k_out[i, m] = _inverse_condition(x * x + y * y, u * u + r3 * r3, d4 * d4, -y * zz, d4 * (y * c2 * s3 + x * c3),
                                      -d4 * r3 * s3, det)
        m += 1
    return m


@_jit
def section_conditioning(d2, d3, r2, r3, d4, scale, rho, z, probes, probe_c, probe_s, phases):
    """ik.section_conditioning of the unit design ``(d2, d3, r2, r3, d4)`` (length scale ``scale``, about 1) at
    the points ``(rho, z)``: ``theta2, theta3, kinv`` (n, 4, valid first, NaN-padded), ``count`` and ``bad`` (rows
    the reference must solve: their other outputs are meaningless)."""
    n = len(rho)
    out_t2, out_t3, out_k = np.full((n, 4), np.nan), np.full((n, 4), np.nan), np.full((n, 4), np.nan)
    count = np.zeros(n, dtype=np.int64)
    bad = np.zeros(n, dtype=np.bool_)
    roots, slot_t3, slot_x = np.empty(4), np.empty(4), np.empty(4)
    for i in range(n):
        m = _point(d2, d3, r2, r3, d4, scale, rho[i], z[i], probes, probe_c, probe_s, phases, True, roots, slot_t3,
                   slot_x, out_t2, out_t3, out_k, i)
        if m < 0:
            bad[i] = True
        else:
            count[i] = m
    return out_t2, out_t3, out_k, count, bad


@_jit
def section_best(d2, d3, r2, r3, d4, scale, rho, z, probes, probe_c, probe_s, phases, beyond):
    """The largest and smallest ``k^-1`` over each point's solutions (0 where there is none) and their number:
    ``best, worst, count, bad`` (see :func:`section_conditioning`), without the joint angles.

    Points with ``rho^2 + z^2 > beyond`` are not solved: the caller passes a bound beyond the reach by far more than
    the IK's forward-kinematics tolerance, where the reference finds no solution (no configuration comes within that
    tolerance of the point)."""
    n = len(rho)
    best, worst = np.zeros(n), np.zeros(n)
    count = np.zeros(n, dtype=np.int64)
    bad = np.zeros(n, dtype=np.bool_)
    roots, slot_t3, slot_x = np.empty(4), np.empty(4), np.empty(4)
    scratch, k_row = np.empty((1, 4)), np.empty((1, 4))
    for i in range(n):
        if rho[i] * rho[i] + z[i] * z[i] > beyond:
            continue
        m = _point(d2, d3, r2, r3, d4, scale, rho[i], z[i], probes, probe_c, probe_s, phases, False, roots, slot_t3,
                   slot_x, scratch, scratch, k_row, 0)
        if m < 0:
            bad[i] = True
            continue
        count[i] = m
        if m:  # np.fmax / np.fmin over the solutions: NaN values are skipped unless all are NaN
            hi, lo = np.nan, np.nan
            for k in range(m):
                v = k_row[0, k]
                if not np.isnan(v):
                    hi = v if np.isnan(hi) or v > hi else hi
                    lo = v if np.isnan(lo) or v < lo else lo
            best[i], worst[i] = hi, lo
    return best, worst, count, bad


# -- singular curves (orthorobots.analysis.singular._refine, depth first) --
@_jit
def _singular_sample(d2, d3, r2, r3, d4, small, t3, t2_out, rho_out, z_out, k):
    """singular._sample at one theta3, into row ``k`` of the outputs."""
    c3, s3 = np.cos(t3), np.sin(t3)
    u = d3 + d4 * c3
    lead = c3 * r2 - d3 * s3
    a, b, c = lead * u, lead * r3, -d2 * s3 * u
    amp = np.sqrt(a * a + b * b)
    good = amp > small
    ratio = -c / amp if good else np.inf
    if not abs(ratio) <= 1.0:
        for j in range(2):
            t2_out[k, j], rho_out[k, j], z_out[k, j] = np.nan, np.nan, np.nan
        return
    cd = min(max(ratio, -1.0), 1.0)
    sd = np.sqrt(max(1.0 - cd * cd, 0.0))
    safe = amp if good else 1.0
    cp, sp = a / safe, b / safe
    phase = np.arctan2(b, a)
    delta = np.arccos(cd)
    y = r2 + d4 * s3
    for j in range(2):
        t2_out[k, j] = phase + delta if j == 0 else phase - delta
        c2 = cp * cd - sp * sd if j == 0 else cp * cd + sp * sd
        s2 = sp * cd + cp * sd if j == 0 else sp * cd - cp * sd
        x = d2 + c2 * u + r3 * s2
        rho_out[k, j] = np.sqrt(x * x + y * y)
        z_out[k, j] = r3 * c2 - s2 * u


@_jit
def _nan_min(a, b):
    """np.minimum (NaN propagates)."""
    if np.isnan(a) or np.isnan(b):
        return np.nan
    return min(a, b)


@_jit
def _grow2(a, size):
    out = np.empty((size, a.shape[1]))
    out[:a.shape[0]] = a
    return out


@_jit
def _grow1(a, size):
    out = np.empty(size, dtype=a.dtype)
    out[:a.shape[0]] = a
    return out


@_jit
def singular_refine(d2, d3, r2, r3, d4, small, t3_initial, spacing, max_levels):
    """singular._refine: every sample ``(theta3, theta2 (n, 2), rho, z)``, sorted by theta3 (``t3_initial`` is).

    The reference refines level by level and sorts at the end; every interval is split on its two end samples
    alone, so refining each one depth first (to depth ``max_levels``) yields the same samples, and visiting them in
    order (left part, new node, right part) yields them sorted."""
    n0 = len(t3_initial)
    cap = max(4 * n0, 1024)
    t3 = np.empty(cap)
    t2, rho, z = np.empty((cap, 2)), np.empty((cap, 2)), np.empty((cap, 2))
    for k in range(n0):
        t3[k] = t3_initial[k]
        _singular_sample(d2, d3, r2, r3, d4, small, t3[k], t2, rho, z, k)
    n = n0
    order = np.empty(cap, np.int64)
    emitted = 0
    # The stack holds intervals to refine (lo, hi, depth >= 0) and nodes to emit (node, -, -1), popped in order.
    stack_cap = max(4 * n0, 1024)
    s_lo, s_hi, s_depth = np.empty(stack_cap, np.int64), np.empty(stack_cap, np.int64), np.empty(stack_cap, np.int64)
    top = 0
    s_lo[top], s_hi[top], s_depth[top] = n0 - 1, 0, -1
    top += 1
    for k in range(n0 - 1, 0, -1):
        s_lo[top], s_hi[top], s_depth[top] = k - 1, k, 0
        s_lo[top + 1], s_hi[top + 1], s_depth[top + 1] = k - 1, 0, -1
        top += 2
    half = spacing / 2
    while top > 0:
        top -= 1
        lo, hi, depth = s_lo[top], s_hi[top], s_depth[top]
        if depth < 0:
            order[emitted] = lo
            emitted += 1
            continue
        if depth >= max_levels:
            continue
        # _pair_checks
        size, size_nan = 0.0, False
        flip = False
        for c in range(2):
            has_lo, has_hi = np.isfinite(t2[lo, c]), np.isfinite(t2[hi, c])
            dr, dz = rho[hi, c] - rho[lo, c], z[hi, c] - z[lo, c]
            gap = np.sqrt(dr * dr + dz * dz)
            dr, dz = rho[hi, 1 - c] - rho[lo, c], z[hi, 1 - c] - z[lo, c]
            cross = np.sqrt(dr * dr + dz * dz)
            v = _nan_min(gap, cross) if (has_lo and has_hi) else 0.0
            if np.isnan(v):
                size_nan = True
            elif v > size:
                size = v
            if has_lo != has_hi:
                flip = True
        turning = False
        if flip:
            across = 0.0
            for e in (lo, hi):
                if np.isfinite(t2[e, 0]) and np.isfinite(t2[e, 1]):
                    dr, dz = rho[e, 0] - rho[e, 1], z[e, 0] - z[e, 1]
                    across = max(across, np.sqrt(dr * dr + dz * dz))
            turning = across > half
        big = (not size_nan) and size > spacing
        if not ((big or turning) and t3[hi] - t3[lo] > 1e-12):
            continue
        counts = 16 if turning else int(min(max(np.ceil(1.25 * size / spacing), 2.0), 256.0))
        if n + counts > cap:
            cap = max(2 * cap, n + counts)
            t3, order = _grow1(t3, cap), _grow1(order, cap)
            t2, rho, z = _grow2(t2, cap), _grow2(rho, cap), _grow2(z, cap)
        if top + 2 * counts > stack_cap:
            stack_cap = max(2 * stack_cap, top + 2 * counts)
            s_lo, s_hi, s_depth = _grow1(s_lo, stack_cap), _grow1(s_hi, stack_cap), _grow1(s_depth, stack_cap)
        a, b = t3[lo], t3[hi]
        first = n
        for j in range(1, counts):
            t3[n] = a + (b - a) * (j / counts)
            _singular_sample(d2, d3, r2, r3, d4, small, t3[n], t2, rho, z, n)
            n += 1
        # [lo .. p1], p1, [p1 .. p2], ..., p_{c-1}, [p_{c-1} .. hi], pushed last first
        right = hi
        for j in range(counts - 1, 0, -1):
            node = first + j - 1
            s_lo[top], s_hi[top], s_depth[top] = node, right, depth + 1
            s_lo[top + 1], s_hi[top + 1], s_depth[top + 1] = node, 0, -1
            top += 2
            right = node
        s_lo[top], s_hi[top], s_depth[top] = lo, right, depth + 1
        top += 1
    order = order[:emitted]
    return t3[order], t2[order], rho[order], z[order]


@_jit
def singular_branches(t3, t2, rho, z):
    """The branch labelling of singular.singular_curves (samples sorted by theta3): the columns swapped after every
    sample where crossing over is closer, then each continuous run of a column (column 0 first) one branch.

    Returns ``theta2`` (wrapped), ``theta3``, ``rho``, ``z``, ``branch`` (concatenated runs) and the number of
    branches."""
    n = len(t3)
    t2_in, rho_in, z_in = t2, rho, z  # the comparisons are made on the samples as given
    t2, rho, z = t2.copy(), rho.copy(), z.copy()
    parity = False
    for i in range(1, n):
        direct, crossed = 0.0, 0.0
        for c in range(2):
            dr, dz = rho_in[i, c] - rho_in[i - 1, c], z_in[i, c] - z_in[i - 1, c]
            v = np.sqrt(dr * dr + dz * dz)
            direct += 0.0 if np.isnan(v) else v
            dr, dz = rho_in[i, 1 - c] - rho_in[i - 1, c], z_in[i, 1 - c] - z_in[i - 1, c]
            v = np.sqrt(dr * dr + dz * dz)
            crossed += 0.0 if np.isnan(v) else v
        if crossed < direct:
            parity = not parity
        if parity:
            t2[i, 0], t2[i, 1] = t2_in[i, 1], t2_in[i, 0]
            rho[i, 0], rho[i, 1] = rho_in[i, 1], rho_in[i, 0]
            z[i, 0], z[i, 1] = z_in[i, 1], z_in[i, 0]
    size = 0
    for c in range(2):
        for i in range(n):
            if np.isfinite(t2[i, c]):
                size += 1
    out_t2, out_t3, out_rho, out_z = np.empty(size), np.empty(size), np.empty(size), np.empty(size)
    branch = np.empty(size, dtype=np.int64)
    label, m = -1, 0
    for c in range(2):
        previous = False
        for i in range(n):
            here = np.isfinite(t2[i, c])
            if not here:
                previous = False
                continue
            if not previous:
                label += 1
            previous = True
            out_t2[m], out_t3[m], out_rho[m], out_z[m], branch[m] = _wrap(t2[i, c]), t3[i], rho[i, c], z[i, c], label
            m += 1
    return out_t2, out_t3, out_rho, out_z, branch, label + 1


# -- grid helpers of the square searches (orthorobots.analysis.squares.grid_candidates, orthorobots.analysis.rdw) --
@_jit
def grid_candidates(mask, slack, most):
    """squares.grid_candidates: ``(rows, cols, dists)`` of the chosen local maxima of the chessboard distance, best
    first (ties by row, then column), each more than 2 nodes from those chosen before, at most ``most``."""
    dist = chessboard_distance(mask)
    rows, cols = mask.shape
    best = 0
    for i in range(rows):
        for j in range(cols):
            best = max(best, dist[i, j])
    out_r, out_c, out_d = np.empty(most, np.int64), np.empty(most, np.int64), np.empty(most, np.int64)
    m = 0
    level = best
    while level >= best - slack and level > 0 and m < most:
        for i in range(rows):
            for j in range(cols):
                if dist[i, j] != level or not mask[i, j]:
                    continue
                peak = True  # dist equals the largest over its 3 x 3 neighbourhood inside the grid
                for a in range(max(i - 1, 0), min(i + 2, rows)):
                    for b in range(max(j - 1, 0), min(j + 2, cols)):
                        if dist[a, b] > level:
                            peak = False
                if not peak:
                    continue
                far = True
                for k in range(m):
                    if max(abs(i - out_r[k]), abs(j - out_c[k])) <= 2:
                        far = False
                        break
                if far and m < most:
                    out_r[m], out_c[m], out_d[m] = i, j, level
                    m += 1
        level -= 1
    return out_r[:m].copy(), out_c[:m].copy(), out_d[:m].copy()


@_jit
def singular_mask(rho, z, rho0, z0, h, nz, nr):
    """rdw._singular_mask: the grid nodes whose cell holds one of the points."""
    mask = np.zeros((nz, nr), dtype=np.bool_)
    for k in range(len(rho)):
        col = np.rint((rho[k] - rho0) / h)
        row = np.rint((z[k] - z0) / h)
        if col >= 0 and col < nr and row >= 0 and row < nz:
            mask[int(row), int(col)] = True
    return mask


@_jit
def coarse_keep(branch, k):
    """rdw._coarse_singular for sorted labels: every ``k``-th point of each branch's run and its last point."""
    n = len(branch)
    keep = np.zeros(n, dtype=np.bool_)
    start = 0
    for i in range(n):
        if i > 0 and branch[i] != branch[i - 1]:
            start = i
            keep[i - 1] = True
        if (i - start) % k == 0:
            keep[i] = True
    if n:
        keep[n - 1] = True
    return keep

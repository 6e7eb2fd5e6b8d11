"""Compiled kernels (numba) of the closed-form IK and ``k^-1`` per point: the loop form of
:func:`orthorobots.robot.ik.section_conditioning` and :func:`~orthorobots.robot.ik.section_best` (the roots of
:func:`orthorobots.robot.trigpoly.trig_roots` with its closed form's checks, and
:func:`orthorobots.robot.conditioning.gram_inverse_condition`), giving the numpy reference's numbers
(``tests/test_engine.py``).  A row whose checks fail is flagged ``bad`` (the caller solves it with the reference); a
call the reference solves by the companion matrix gets its roots (``given``).  The tolerances are the reference's,
passed as an argument (:func:`orthorobots.robot.ik.kernel_arguments`; see :mod:`orthorobots.engine`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from orthorobots.engine import JIT_OPTIONS
from orthorobots.robot._rows import TWO_PI

__all__ = ["section_best", "section_conditioning"]

_jit = numba.njit(**JIT_OPTIONS)
#: The same, inlined into its callers: every per-point function (a call per point costs the reference counting of
#: its array arguments, about a fifth of the kernel's time).
_inline = numba.njit(**JIT_OPTIONS, inline="always")
SQRT3 = math.sqrt(3.0)


@_inline
def _wrap(t):
    y = t + np.pi
    return y - TWO_PI * np.floor(y / TWO_PI) - np.pi


@_inline
def _first_order(a0, a1, b1):
    """trigpoly._first_order for one row: two roots (NaN when none), wrapped."""
    amp = np.sqrt(a1 * a1 + b1 * b1)
    ratio = -a0 / amp if amp > 0 else np.inf
    if not abs(ratio) <= 1.0:
        return np.nan, np.nan
    phase = np.arctan2(b1, a1)
    delta = np.arccos(min(max(ratio, -1.0), 1.0))
    return _wrap(phase + delta), _wrap(phase - delta)


@_inline
def _cos_third(y, g):
    """trigpoly.cos_third_arccos: ``cos(arccos(y) / 3)`` by a Halley step from ``g`` (its TRISECT_GUESS)."""
    t = np.sqrt(min(max(1.0 + y, 0.0), 2.0))
    f = g[0] + t * (g[1] + t * (g[2] + t * (g[3] + t * (g[4] + t * g[5]))))
    tf = t * f
    h = f * f * (6.0 + 4.0 * tf) - 1.0
    slope = 12.0 * f * (1.0 + tf)
    return 0.5 + t * (f - 2.0 * h * slope / (2.0 * slope * slope - h * (12.0 + 24.0 * tf)))


@_inline
def _cubic(a, b, c, tol):
    """trigpoly._largest_cubic_root for one row."""
    p = b - a * a / 3.0
    q = 2.0 * a * a * a / 27.0 - a * b / 3.0 + c
    p3 = p / 3.0
    disc = (q / 2.0) * (q / 2.0) + p3 * p3 * p3
    if disc > 0:
        sq = np.sqrt(disc)
        u = np.cbrt(-q / 2.0 - (sq if q >= 0 else -sq))
        m = (u - (p / (3.0 * u) if u != 0 else 0.0)) - a / 3.0
    else:
        neg = min(p, 0.0)
        amp = 2.0 * np.sqrt(-neg / 3.0)
        arg = (3.0 * q / (2.0 * neg) if neg < 0 else 0.0) * np.sqrt(-3.0 / (neg if neg < 0 else -1.0))
        m = amp * _cos_third(arg, tol.trisect) - a / 3.0
    for _ in range(2):
        value = ((m + a) * m + b) * m + c
        slope = (3.0 * m + 2.0 * a) * m + b
        m = m - value / slope if abs(slope) > tol.tiny else m
    return m


@_inline
def _quadratic(b, c, tol, out, k):
    """trigpoly._quadratic_roots for one row, into ``out[k], out[k + 1]``."""
    disc = b * b - 4.0 * c
    disc = 0.0 if -tol <= disc < 0 else disc
    sq = np.sqrt(disc) if disc >= 0 else np.nan
    first = (-b - (sq if b >= 0 else -sq)) / 2.0
    out[k], out[k + 1] = first, (c / first if first != 0 else -b / 2.0)


@_inline
def _half_angle(x, cp, sp):
    """trigpoly.half_angle_cos_sin: cos and sin of ``phi + 2 atan(x)`` (``cp, sp = cos phi, sin phi``)."""
    big = abs(x) > 1.0
    v = 1.0 / x if big else x
    v2 = v * v
    d = 1.0 / (1.0 + v2)
    c, s = (v2 - 1.0 if big else 1.0 - v2) * d, 2.0 * v * d
    return cp * c - sp * s, sp * c + cp * s


@_inline
def _turned(c, s, delta):
    """trigpoly.turned_cos_sin: cos and sin of ``t - delta`` from those of ``t`` (Taylor series of the step's)."""
    d2 = delta * delta
    cd = 1.0 - d2 * (0.5 - d2 * (1.0 / 24.0))
    sd = delta * (1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0)))
    return c * cd + s * sd, s * cd - c * sd


@_inline
def _general(a0, a1, b1, a2, b2, probes, probe_c, probe_s, phases, tol, t, cos, sin, scratch, angles):
    """trigpoly._closed_form_roots and one guarded Newton step for one unit row, into ``t[0:4]`` (only if ``angles``)
    and ``cos, sin``; True when the row fails the checks (then the reference must solve it)."""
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
    m = _cubic(p, p * p / 4.0 - r, -q * q / 8.0, tol)
    m = 0.0 if m < 0 else m
    if not np.isfinite(m):
        return True
    s = np.sqrt(2.0 * m)
    q_s = q / s if s > 0 else 0.0
    alpha, beta = p / 2.0 + m + q_s / 2.0, p / 2.0 + m - q_s / 2.0
    size = 1.0 + abs(p) + abs(q) + abs(r)
    w = abs(s) / 2.0 + abs(shift)
    spread = 1.0 + w * w
    near = tol.circle2 * spread * spread
    _quadratic(-s, alpha, near, t, 0)
    _quadratic(s, beta, near, t, 2)
    if abs(alpha * beta - r) > tol.check * size * (1.0 + m) * (1.0 + m):
        return True
    values, slopes = scratch[0], scratch[1]
    for k in range(4):  # the residual check; cos and sin of each root from x, for it and for Newton's step
        x = t[k] - shift
        c, sn = _half_angle(x, cp, sp)
        if angles:
            t[k] = phi + 2.0 * np.arctan(x)
        c2, s2 = 2.0 * c * c - 1.0, 2.0 * sn * c
        values[k] = a0 + a1 * c + b1 * sn + a2 * c2 + b2 * s2
        slopes[k] = -a1 * sn + b1 * c - 2 * a2 * s2 + 2 * b2 * c2
        if abs(values[k]) > tol.residual:
            return True
        cos[k], sin[k] = c, sn
    for k in range(4):  # one guarded Newton step
        value, slope = values[k], slopes[k]
        if np.isnan(cos[k]):
            continue
        step = value / slope if abs(slope) > tol.tiny else 0.0
        delta = min(max(step, -tol.newton), tol.newton)
        c, sn = _turned(cos[k], sin[k], delta)
        if abs(a0 + a1 * c + b1 * sn + a2 * (2.0 * c * c - 1.0) + b2 * (2.0 * sn * c)) < abs(value):
            cos[k], sin[k] = c, sn
            if angles:
                t[k] = t[k] - delta
    return False


@_inline
def _coefficients(d2, d3, r2, r3, d4, k0, zz):
    """ik.theta3_polynomial at one point (``k0 = rho^2 + z^2 -`` the sum of the squared lengths)."""
    if d2 == 0.0:
        return k0, -2 * d4 * d3, -2 * d4 * r2, 0.0, 0.0
    return (k0 * k0 + 2 * d4 * d4 * (d3 * d3 + r2 * r2) - 4 * d2 * d2 * (d3 * d3 + d4 * d4 / 2 + r3 * r3 - zz * zz),
            -4 * k0 * d4 * d3 - 8 * d2 * d2 * d3 * d4, -4 * k0 * d4 * r2,
            2 * d4 * d4 * (d3 * d3 - r2 * r2) - 2 * d2 * d2 * d4 * d4, 4 * d4 * d4 * d3 * r2)


@_inline
def _unit_row(g, zero):
    """trigpoly.trig_roots' scaling and degree tests of one row ``g``: ``(a0, a1, b1, a2, b2, deg1, deg2)``."""
    scale = max(abs(g[0]), abs(g[1]), abs(g[2]), abs(g[3]), abs(g[4]))
    if scale == 0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, False, False
    a0, a1, b1, a2, b2 = g[0] / scale, g[1] / scale, g[2] / scale, g[3] / scale, g[4] / scale
    return a0, a1, b1, a2, b2, np.sqrt(a1 * a1 + b1 * b1) > zero, np.sqrt(a2 * a2 + b2 * b2) > zero


@_inline
def _roots(g, probes, probe_c, probe_s, phases, tol, t, cos, sin, scratch, angles):
    """trigpoly._roots_cos_sin for one row into ``t, cos, sin`` (sorted, NaN last; without ``angles`` a quartic's
    roots are neither computed nor sorted, only their cos and sin): 0 for a row solved without the quartic, 1 for a
    quartic solved, 2 for a quartic that fails the checks (the reference must solve it)."""
    t[:], cos[:], sin[:] = np.nan, np.nan, np.nan
    a0, a1, b1, a2, b2, deg1, deg2 = _unit_row(g, tol.zero)
    if not deg2:
        if not deg1 and abs(a0) <= tol.zero:
            return 0  # identically zero (or all coefficients 0): no isolated roots
        t[0], t[1] = _first_order(a0, a1, b1)
    elif not deg1:
        h0, h1 = _first_order(a0, a2, b2)
        t[0], t[1], t[2], t[3] = _wrap(h0 / 2.0), _wrap(h1 / 2.0), _wrap(h0 / 2.0 + np.pi), _wrap(h1 / 2.0 + np.pi)
    else:
        if _general(a0, a1, b1, a2, b2, probes, probe_c, probe_s, phases, tol, t, cos, sin, scratch, angles):
            return 2
        if angles:
            for k in range(4):
                t[k] = _wrap(t[k])
            _sort(t, cos, sin)
        return 1
    _sort(t, cos, sin)
    for k in range(4):
        cos[k], sin[k] = np.cos(t[k]), np.sin(t[k])
    return 0


@_inline
def _sort(t, cos, sin):
    """trigpoly's sort_rows of one row of four (NaN last), ``cos`` and ``sin`` carried."""
    for i, j in ((0, 1), (2, 3), (0, 2), (1, 3), (1, 2)):
        x = np.inf if np.isnan(t[i]) else t[i]
        y = np.inf if np.isnan(t[j]) else t[j]
        if y < x:
            t[i], t[j], cos[i], cos[j], sin[i], sin[j] = y, x, cos[j], cos[i], sin[j], sin[i]
        else:
            t[i], t[j] = x, y
    for k in range(4):
        t[k] = np.nan if np.isinf(t[k]) else t[k]


@_inline
def _inverse_condition(a11, a22, a33, a12, a13, a23, det_j, g):
    """conditioning.gram_inverse_condition for one matrix (``g``: trigpoly.TRISECT_GUESS)."""
    q = (a11 + a22 + a33) / 3.0
    p1 = a12 * a12 + a13 * a13 + a23 * a23
    p2 = (a11 - q) * (a11 - q) + (a22 - q) * (a22 - q) + (a33 - q) * (a33 - q) + 2.0 * p1
    p = np.sqrt(p2 / 6.0)
    if p > 0:
        b11, b22, b33 = (a11 - q) / p, (a22 - q) / p, (a33 - q) / p
        b12, b13, b23 = a12 / p, a13 / p, a23 / p
        det_b = b11 * (b22 * b33 - b23 * b23) - b12 * (b12 * b33 - b23 * b13) + b13 * (b12 * b23 - b22 * b13)
        cos_phi = _cos_third(det_b / 2.0, g)
        sin_phi = np.sqrt(max(1.0 - cos_phi * cos_phi, 0.0))
        lam1 = q + 2.0 * p * cos_phi
        lam3_direct = q - p * (cos_phi + SQRT3 * sin_phi)
    else:
        lam1, lam3_direct = q, q
    lam2 = max(3.0 * q - lam1 - lam3_direct, 0.0)
    denom = lam1 * lam2
    lam3 = min(det_j * det_j / denom if denom > 0 else max(lam3_direct, 0.0), lam2)
    top = np.sqrt(max(lam1, 0.0))
    return np.sqrt(lam3) / top if top > 0 else 0.0


@_inline
def _slots(d2, d3, r2, r3, d4, scale, zz, k0, roots, tol, slots):
    """The four candidate solutions of a point from its theta3 ``roots`` (angles, cos, sin), the same for ``(rho, -z)``:
    the columns of ``slots`` hold theta3, X, cos and sin of theta3 (NaN: no candidate) and ``u = d3 + d4 c3``."""
    for k in range(2 if d2 == 0.0 else 4):
        t3, c3, s3 = roots[0, k], roots[1, k], roots[2, k]
        u = d3 + d4 * c3
        if d2 == 0.0:  # slots [+X of root 0, +X of root 1, -X of root 0, -X of root 1]
            radicand = u * u + r3 * r3 - zz * zz
            root = np.sqrt(max(radicand, 0.0)) if radicand >= -tol.radicand * scale * scale else np.nan
            slots[0, k], slots[1, k], slots[2, k], slots[3, k], slots[4, k] = t3, root, c3, s3, u
            slots[0, k + 2], slots[1, k + 2], slots[2, k + 2], slots[3, k + 2], slots[4, k + 2] = t3, -root, c3, s3, u
        else:
            big_x = (k0 - 2 * d4 * (d3 * c3 + r2 * s3)) / (2 * d2)
            slots[0, k], slots[1, k], slots[2, k], slots[3, k], slots[4, k] = t3, big_x, c3, s3, u


@_inline
def _solutions(d2, d3, r2, r3, d4, scale, rr, zz, slots, tol, angles, t2_out, t3_out, k_out, i):
    """ik.section_conditioning at one point from its candidate ``slots`` (see :func:`_slots`) into row ``i`` of
    ``t2_out, t3_out, k_out`` (valid solutions first; the angles only when ``angles``): the number of solutions."""
    fk_tol = tol.fk * max(scale, 1.0)
    m = 0
    for k in range(4):
        t3, big_x, c3, s3, u = slots[0, k], slots[1, k], slots[2, k], slots[3, k], slots[4, k]
        if not np.isfinite(c3):  # an empty slot: not a solution (cos theta3 is finite where theta3 is)
            continue
        norm = u * u + r3 * r3
        good = norm > tol.norm * scale * scale
        safe = norm if good else 1.0
        c2 = (u * big_x + r3 * zz) / safe
        s2 = (r3 * big_x - u * zz) / safe
        # theta2 = arctan2(s2, c2) is finite exactly when neither is NaN (the reference's validity test)
        if not good or np.isnan(c2) or np.isnan(s2):
            continue
        t2 = np.arctan2(s2, c2) if angles else 0.0
        length = np.sqrt(c2 * c2 + s2 * s2)
        length = length if length > 0 else 1.0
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
                                      -d4 * r3 * s3, det, tol.trisect)
        m += 1
    return m


@_inline
def _section(d2, d3, r2, r3, d4, scale, rho, z, probes, probe_c, probe_s, phases, tol, given, beyond, mirror,
             angles):
    """The loop of :func:`section_conditioning` (``angles``: theta2, theta3, ``k^-1`` of every solution, (n, 4))
    and of :func:`section_best` (only the largest and smallest ``k^-1`` of each point)."""
    n = len(rho)
    shape = (n if angles else 1, 4)
    out_t2, out_t3, out_k = np.full(shape, np.nan), np.full(shape, np.nan), np.full(shape, np.nan)
    best, worst = np.zeros(n), np.zeros(n)
    count, bad, general = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.bool_), np.zeros(n, dtype=np.bool_)
    roots, slots, work = np.empty((3, 4)), np.empty((5, 4)), np.empty((2, 4))
    for i in range(n):
        j = mirror[i] if len(mirror) else -1
        if j == -2:
            continue
        k0 = rho[i] * rho[i] + z[i] * z[i] - d2 * d2 - r3 * r3 - d3 * d3 - d4 * d4 - r2 * r2
        if rho[i] * rho[i] + z[i] * z[i] > beyond:  # not solved; whether its polynomial is a quartic
            deg1, deg2 = _unit_row(_coefficients(d2, d3, r2, r3, d4, k0, z[i]), tol.zero)[5:]
            general[i] = deg1 and deg2
            if j >= 0:
                general[j] = general[i]
            continue
        if len(given):
            kind, roots[0], roots[1], roots[2] = 0, given[i], np.cos(given[i]), np.sin(given[i])
        else:  # the same roots for (rho, -z) (z enters as z^2); best, worst and count need no angles nor order
            kind = _roots(_coefficients(d2, d3, r2, r3, d4, k0, z[i]), probes, probe_c, probe_s, phases, tol,
                          roots[0], roots[1], roots[2], work, angles)
        if kind != 2:
            _slots(d2, d3, r2, r3, d4, scale, z[i], k0, roots, tol, slots)
        for p in (i, j):
            if p < 0:
                continue
            general[p] = kind > 0
            if kind == 2:
                bad[p] = True
                continue
            row = p if angles else 0
            count[p] = m = _solutions(d2, d3, r2, r3, d4, scale, rho[p], z[p], slots, tol, angles, out_t2, out_t3,
                                      out_k, row)
            hi, lo = np.nan, np.nan  # np.fmax / np.fmin over the solutions: NaN skipped unless all are NaN
            for k in range(m):
                v = out_k[row, k]
                hi = v if np.isnan(hi) or v > hi else hi
                lo = v if np.isnan(lo) or v < lo else lo
            best[p], worst[p] = (hi, lo) if m else (0.0, 0.0)
    return out_t2, out_t3, out_k, best, worst, count, bad, general


@_jit
def section_conditioning(d2, d3, r2, r3, d4, scale, rho, z, probes, probe_c, probe_s, phases, tol, given):
    """:func:`orthorobots.robot.ik.section_conditioning` of the unit design ``(d2, d3, r2, r3, d4)`` (length scale
    ``scale``); ``given`` (when not empty) holds the theta3 roots of every point, already found."""
    t2, t3, kinv, _, _, count, bad, general = _section(d2, d3, r2, r3, d4, scale, rho, z, probes, probe_c, probe_s,
                                                       phases, tol, given, np.inf, np.empty(0, dtype=np.int64), True)
    return t2, t3, kinv, count, bad, general


@_jit
def section_best(d2, d3, r2, r3, d4, scale, rho, z, probes, probe_c, probe_s, phases, tol, beyond, mirror):
    """:func:`orthorobots.robot.ik.section_best` of the unit design ``(d2, d3, r2, r3, d4)`` (length scale
    ``scale``).  ``mirror[i]`` (when ``mirror`` is not empty) is the index of the point ``(rho[i], -z[i])``, which is
    then solved with point ``i`` from the same roots (they depend on z through ``z^2`` only), -1 if there is none, -2
    for a point that is solved with its mirror image."""
    return _section(d2, d3, r2, r3, d4, scale, rho, z, probes, probe_c, probe_s, phases, tol, np.empty((0, 4)),
                    beyond, mirror, False)[3:]

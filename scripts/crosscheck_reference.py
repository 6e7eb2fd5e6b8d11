#!/usr/bin/env python
"""Independent brute-force cross-check: 3R orthogonal manipulator (modified DH),
workspace half-section, conditioning k^-1 = smin/smax (max over IK solutions),
regular (singularity-free) square and RDW square (k^-1 > kmin).

Method
------
1. FK/Jacobian by explicit batched 4x4 products T = Rx(a) Tx(d) Rz(th) Tz(r);
   Jacobian columns = derivative of the matrix product (dRz/dth = Rz @ S).
2. Dense joint grid (theta2, theta3) in [-pi,pi)^2 (N x N).  Every sample is
   assigned to the (rho,z) cell it falls into and then Newton-projected (2x2
   Newton on (rho,z)) onto the cell CENTRE -> exact IK solution at the centre on
   that sample's branch.  Per cell: max (and min) of k^-1 over the converged
   solutions.  Cells whose centre no sample reaches = outside workspace.
3. Singular set: det J = 0 contour in joint space (marching squares on the
   periodic det grid), densified and mapped by FK -> dense cloud of singular
   points in (rho,z) (contains the workspace boundary).  z axis (rho=0) added
   analytically.
4. Squares: (a) discrete DP on the boolean cell grid, (b) continuous: maximise
   over centres c the Chebyshev distance from c to the obstacle set
   (singular cloud [+ densified k^-1=kmin contour of the cell-centre field]),
   limited by rho_c (z axis).  Error bars from grid h vs 2h and the DP.
5. Verification: independent multi-seed vectorised Newton IK on points of the
   final squares (and on a 1% enlarged square).
"""
import argparse
import json
import os
import time
from pathlib import Path

import contourpy
import numpy as np
from scipy.optimize import minimize
from scipy.spatial import cKDTree

OUT = os.environ.get("CROSSCHECK_OUT", "crosscheck-out")  # folder of the raw results and fields (see main)
REFERENCE = Path(__file__).resolve().parent.parent / "tests" / "reference_crosscheck.json"
SOURCE = ("independent brute-force computation (forward rasterisation of a 2000x2000 joint grid, Newton projection, "
          "continuous largest-square search); see scripts/crosscheck_reference.py")

T0 = time.time()
KMIN = 0.25
S_GEN = np.zeros((4, 4))
S_GEN[0, 1] = -1.0
S_GEN[1, 0] = 1.0


def Rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def Tx(d):
    M = np.eye(4)
    M[0, 3] = d
    return M


def Tz(r):
    M = np.eye(4)
    M[2, 3] = r
    return M


def Rz_batch(th):
    th = np.asarray(th, dtype=float).ravel()
    c, s = np.cos(th), np.sin(th)
    R = np.zeros((th.size, 4, 4))
    R[:, 0, 0] = c
    R[:, 0, 1] = -s
    R[:, 1, 0] = s
    R[:, 1, 1] = c
    R[:, 2, 2] = 1
    R[:, 3, 3] = 1
    return R


def dh_batch(alpha, d, th, r):
    """T_j = Rx(alpha) Tx(d) Rz(th) Tz(r) and dT_j/dth (batched)."""
    A = Rx(alpha) @ Tx(d)
    R = Rz_batch(th)
    B = Tz(r)
    T = A @ R @ B
    dT = A @ (R @ S_GEN) @ B
    return T, dT


class Robot:
    def __init__(self, d2=0.0, d3=0.0, r2=0.0, r3=0.0, d4=0.0):
        self.d2, self.d3, self.r2, self.r3, self.d4 = d2, d3, r2, r3, d4
        self.e4 = Tx(d4) @ np.array([0, 0, 0, 1.0])  # tip in frame 3
        self.L = max(d2 + d3 + r2 + r3 + d4, 1e-9)

    def T2(self, th2):
        return dh_batch(-np.pi / 2, self.d2, th2, self.r2)

    def T3(self, th3):
        return dh_batch(np.pi / 2, self.d3, th3, self.r3)

    def fk_full(self, th1, th2, th3):
        """Full FK with theta1 (for checks)."""
        T1, _ = dh_batch(0.0, 0.0, th1, 0.0)
        T2, _ = self.T2(th2)
        T3, _ = self.T3(th3)
        return (T1 @ T2 @ T3 @ self.e4)[:, :3]

    def fk_jac(self, th2, th3):
        """theta1 = 0.  p (n,3), J (n,3,3) (columns d/dth1, d/dth2, d/dth3)."""
        T2, dT2 = self.T2(th2)
        T3, dT3 = self.T3(th3)
        v3 = T3 @ self.e4            # (n,4)
        w3 = dT3 @ self.e4
        p = np.einsum('nij,nj->ni', T2, v3)
        c2 = np.einsum('nij,nj->ni', dT2, v3)
        c3 = np.einsum('nij,nj->ni', T2, w3)
        c1 = p @ S_GEN.T             # dT1/dth1 at th1=0 is S_GEN
        J = np.stack([c1[:, :3], c2[:, :3], c3[:, :3]], axis=2)
        return p[:, :3], J


def kinv(J):
    s = np.linalg.svd(J, compute_uv=False)
    return s[:, -1] / np.maximum(s[:, 0], 1e-300)


def det3(J):
    return np.linalg.det(J)


def newton_rz(rob, t2, t3, rt, zt, iters=7, maxstep=0.3):
    """2x2 Newton on (rho(t2,t3), z(t2,t3)) = (rt, zt)."""
    t2 = t2.copy()
    t3 = t3.copy()
    for _ in range(iters):
        p, J = rob.fk_jac(t2, t3)
        rho = np.hypot(p[:, 0], p[:, 1])
        rho_s = np.maximum(rho, 1e-12)
        F0 = rho - rt
        F1 = p[:, 2] - zt
        a11 = (p[:, 0] * J[:, 0, 1] + p[:, 1] * J[:, 1, 1]) / rho_s
        a12 = (p[:, 0] * J[:, 0, 2] + p[:, 1] * J[:, 1, 2]) / rho_s
        a21 = J[:, 2, 1]
        a22 = J[:, 2, 2]
        dd = a11 * a22 - a12 * a21
        dd = np.where(np.abs(dd) < 1e-14, 1e-14, dd)
        s2 = -(a22 * F0 - a12 * F1) / dd
        s3 = -(-a21 * F0 + a11 * F1) / dd
        nrm = np.hypot(s2, s3)
        fac = np.minimum(1.0, maxstep / np.maximum(nrm, 1e-300))
        t2 += fac * s2
        t3 += fac * s3
    p, J = rob.fk_jac(t2, t3)
    rho = np.hypot(p[:, 0], p[:, 1])
    res = np.maximum(np.abs(rho - rt), np.abs(p[:, 2] - zt))
    return t2, t3, res, J


def densify(P, s):
    """Insert points along polyline P (m,2) so that spacing <= s."""
    if len(P) < 2:
        return P
    d = np.diff(P, axis=0)
    L = np.hypot(d[:, 0], d[:, 1])
    k = np.maximum(1, np.ceil(L / s).astype(int))
    idx = np.repeat(np.arange(len(d)), k)
    start = np.cumsum(k) - k
    t = (np.arange(k.sum()) - np.repeat(start, k)) / np.repeat(k, k)
    out = P[idx] + t[:, None] * d[idx]
    return np.vstack([out, P[-1:]])


def densify_k(P, k):
    d = np.diff(P, axis=0)
    idx = np.repeat(np.arange(len(d)), k)
    start = np.cumsum(k) - k
    t = (np.arange(k.sum()) - np.repeat(start, k)) / np.repeat(k, k)
    out = P[idx] + t[:, None] * d[idx]
    return np.vstack([out, P[-1:]])


def map_rz(rob, SJ, CH=400000):
    out = []
    for a in range(0, len(SJ), CH):
        p, _ = rob.fk_jac(SJ[a:a + CH, 1], SJ[a:a + CH, 0])
        out.append(np.c_[np.hypot(p[:, 0], p[:, 1]), p[:, 2]])
    return np.vstack(out) if out else np.zeros((0, 2))


def largest_square_dp(mask):
    """mask[iz, ir] boolean.  Returns (n, iz_top, ir_right) of largest square."""
    nz, nr = mask.shape
    dp = np.zeros((nz + 1, nr + 1), dtype=np.int32)
    best, bi, bj = 0, 0, 0
    m = mask.astype(np.int32)
    for i in range(nz):
        row = dp[i + 1]
        prev = dp[i]
        mi = m[i]
        for j in range(nr):
            if mi[j]:
                v = min(prev[j], prev[j + 1], row[j]) + 1
                row[j + 1] = v
                if v > best:
                    best, bi, bj = v, i, j
    return best, bi, bj


def ik_multiseed(rob, targets, G=16, iters=30):
    """Independent numeric IK: vectorised damped Newton from a GxG joint seed grid
    for every target (rho,z).  Returns list of arrays of unique solutions."""
    g = -np.pi + 2 * np.pi * (np.arange(G) + 0.5) / G
    S2, S3 = np.meshgrid(g, g, indexing='ij')
    S2 = S2.ravel()
    S3 = S3.ravel()
    M = len(targets)
    out = []
    chunk = max(1, 200000 // (G * G))
    for a in range(0, M, chunk):
        tg = targets[a:a + chunk]
        m = len(tg)
        t2 = np.tile(S2, m)
        t3 = np.tile(S3, m)
        rt = np.repeat(tg[:, 0], G * G)
        zt = np.repeat(tg[:, 1], G * G)
        t2, t3, res, J = newton_rz(rob, t2, t3, rt, zt, iters=iters, maxstep=0.2)
        ok = res < 1e-9 * rob.L
        kk = kinv(J)
        dd = det3(J)
        for q in range(m):
            sl = slice(q * G * G, (q + 1) * G * G)
            o = ok[sl]
            if not o.any():
                out.append(np.zeros((0, 4)))
                continue
            a2 = np.mod(t2[sl][o] + np.pi, 2 * np.pi) - np.pi
            a3 = np.mod(t3[sl][o] + np.pi, 2 * np.pi) - np.pi
            np.round(np.c_[a2, a3] * 1e5).astype(np.int64)
            # wrap-safe dedupe: cluster by distance on torus
            sols = []
            for x2, x3, kv, dv in zip(a2, a3, kk[sl][o], dd[sl][o], strict=False):
                dup = False
                for s in sols:
                    e2 = abs(np.mod(x2 - s[0] + np.pi, 2 * np.pi) - np.pi)
                    e3 = abs(np.mod(x3 - s[1] + np.pi, 2 * np.pi) - np.pi)
                    if e2 < 1e-5 and e3 < 1e-5:
                        dup = True
                        break
                if not dup:
                    sols.append((x2, x3, kv, dv))
            out.append(np.array(sols))
    return out


def square_points(c, a, nin=15, nedge=81):
    u = np.linspace(-a / 2, a / 2, nin)
    A, B = np.meshgrid(u, u)
    P = [np.c_[c[0] + A.ravel(), c[1] + B.ravel()]]
    e = np.linspace(-a / 2, a / 2, nedge)
    for s in (-a / 2, a / 2):
        P.append(np.c_[c[0] + s + 0 * e, c[1] + e])
        P.append(np.c_[c[0] + e, c[1] + s + 0 * e])
    return np.vstack(P)


def analyse(name, rob, N=4000, NCELL=400, verify=True, spread_check=False):
    t_start = time.time()
    info = {'params': dict(d2=rob.d2, d3=rob.d3, r2=rob.r2, r3=rob.r3, d4=rob.d4)}
    th = -np.pi + 2 * np.pi * np.arange(N) / N
    dth = 2 * np.pi / N
    T2, dT2 = rob.T2(th)
    T3, dT3 = rob.T3(th)
    v3 = T3 @ rob.e4
    w3 = dT3 @ rob.e4
    RHO = np.empty((N, N))
    ZZ = np.empty((N, N))
    DET = np.empty((N, N))
    R = 200
    for a in range(0, N, R):
        b = min(N, a + R)
        p = np.einsum('iab,jb->ija', T2[a:b], v3)
        c2 = np.einsum('iab,jb->ija', dT2[a:b], v3)
        c3 = np.einsum('iab,jb->ija', T2[a:b], w3)
        c1 = p @ S_GEN.T
        RHO[a:b] = np.hypot(p[..., 0], p[..., 1])
        ZZ[a:b] = p[..., 2]
        DET[a:b] = np.einsum('ijk,ijk->ij', c1[..., :3], np.cross(c2[..., :3], c3[..., :3]))
    # rho_max / z range refinement
    def neg_rho(x):
        p, _ = rob.fk_jac(np.array([x[0]]), np.array([x[1]]))
        return -np.hypot(p[0, 0], p[0, 1])
    i, j = np.unravel_index(np.argmax(RHO), RHO.shape)
    r = minimize(neg_rho, [th[i], th[j]], method='Nelder-Mead',
                 options=dict(xatol=1e-12, fatol=1e-14, maxiter=4000))
    rho_max = max(-r.fun, RHO.max())
    def neg_z(x):
        p, _ = rob.fk_jac(np.array([x[0]]), np.array([x[1]]))
        return -abs(p[0, 2])
    i, j = np.unravel_index(np.argmax(np.abs(ZZ)), ZZ.shape)
    r = minimize(neg_z, [th[i], th[j]], method='Nelder-Mead',
                 options=dict(xatol=1e-12, fatol=1e-14, maxiter=4000))
    zmax = max(-r.fun, np.abs(ZZ).max())
    info['rho_max'] = float(rho_max)
    info['z_max'] = float(zmax)
    info['rho_min_reached'] = float(RHO.min())
    h = rho_max / NCELL
    nr = int(np.ceil(rho_max / h)) + 1
    nzh = int(np.ceil(zmax / h)) + 1
    Z = nzh * h
    nz = 2 * nzh
    rc = (np.arange(nr) + 0.5) * h
    zc = -Z + (np.arange(nz) + 0.5) * h
    # ---- per-cell max/min of k^-1 at the cell centre (Newton projection)
    fmax = np.full(nz * nr, -np.inf)
    fmin = np.full(nz * nr, np.inf)
    t2all = np.repeat(th, N)
    t3all = np.tile(th, N)
    CH = 400000
    rflat = RHO.ravel()
    zflat = ZZ.ravel()
    nfail = 0
    for a in range(0, N * N, CH):
        sl = slice(a, min(N * N, a + CH))
        ir = np.minimum((rflat[sl] / h).astype(np.int64), nr - 1)
        iz = np.clip(((zflat[sl] + Z) / h).astype(np.int64), 0, nz - 1)
        _t2, _t3, res, J = newton_rz(rob, t2all[sl], t3all[sl], rc[ir], zc[iz], iters=5)
        ok = res < 1e-9 * rob.L
        nfail += int((~ok).sum())
        k = kinv(J[ok])
        idx = iz[ok] * nr + ir[ok]
        np.maximum.at(fmax, idx, k)
        np.minimum.at(fmin, idx, k)
    del t2all, t3all
    fmax = fmax.reshape(nz, nr)
    fmin = fmin.reshape(nz, nr)
    inside = np.isfinite(fmax)
    nb_all = np.roll(inside, 1, 0) & np.roll(inside, -1, 0) & np.roll(inside, 1, 1) & np.roll(inside, -1, 1)
    info['holes_cells'] = int((~inside & nb_all).sum())
    print('  stage newton done', time.time() - t_start, 'holes', info['holes_cells'], flush=True)
    F = np.where(inside, fmax, np.nan)
    info['newton_nonconverged_fraction'] = nfail / N ** 2
    # ---- singular set: det=0 contour in periodic joint space
    th_ext = np.append(th, th[0] + 2 * np.pi)
    D_ext = np.empty((N + 1, N + 1))
    D_ext[:N, :N] = DET
    D_ext[N, :N] = DET[0]
    D_ext[:N, N] = DET[:, 0]
    D_ext[N, N] = DET[0, 0]
    cg = contourpy.contour_generator(x=th_ext, y=th_ext, z=D_ext, line_type='Separate')
    lines = cg.lines(0.0)
    s_task = h / 100
    Sp = []
    for L_ in lines:
        if len(L_) < 2:
            continue
        P = densify(L_, dth / 3)
        Q = map_rz(rob, P)
        gap = np.hypot(*np.diff(Q, axis=0).T)
        k = np.maximum(1, np.ceil(gap / s_task).astype(int))
        Sp.append(map_rz(rob, densify_k(P, k)))
    Sp = np.vstack(Sp)
    q = np.round(Sp / (h / 200)).astype(np.int64)
    _, ui = np.unique(q, axis=0, return_index=True)
    Sp = Sp[ui]
    info['n_singular_points'] = len(Sp)
    # touching-zero check: tiny |det| without sign change nearby
    scale = np.abs(DET).max()
    sgn = np.sign(DET)
    ch = np.zeros_like(DET, dtype=bool)
    for ax in (0, 1):
        for sh in (1, -1, 2, -2):
            ch |= sgn != np.roll(sgn, sh, axis=ax)
    aD = np.abs(DET)
    lmin = ((aD <= np.roll(aD, 1, 0)) & (aD <= np.roll(aD, -1, 0))) | \
           ((aD <= np.roll(aD, 1, 1)) & (aD <= np.roll(aD, -1, 1)))
    tiny = (aD < 1e-4 * scale) & ~ch & lmin
    del aD, lmin, ch, sgn
    info['tiny_det_without_sign_change'] = int(tiny.sum())
    if tiny.any():
        ii, jj = np.nonzero(tiny)
        TP = map_rz(rob, np.c_[th[jj], th[ii]])
        dT, _ = cKDTree(Sp).query(TP, p=np.inf)
        info['tiny_det_images_max_dist_to_S_over_h'] = float(dT.max() / h)
        extra = TP[dT > 2 * h]
        info['extra_double_zero_points_added'] = len(extra)
        if len(extra):
            Sp = np.vstack([Sp, extra])
    # singular cells (for the discrete DP)
    sing = np.zeros((nz, nr), dtype=bool)
    ir = np.minimum((Sp[:, 0] / h).astype(np.int64), nr - 1)
    iz = np.clip(((Sp[:, 1] + Z) / h).astype(np.int64), 0, nz - 1)
    sing[iz, ir] = True
    sing[:, 0] = True  # cells touching the z axis
    # ---- symmetry about z=0 and IK-spread of k^-1
    both = inside & inside[::-1]
    info['sym_z_max_abs_diff_fmax'] = float(np.nanmax(np.abs(F - F[::-1])[both]))
    info['sym_z_inside_mask_mismatch_cells'] = int((inside != inside[::-1]).sum())
    Sq = cKDTree(Sp)
    d_s, _ = Sq.query(np.c_[np.repeat(rc[None], nz, 0).ravel(), np.repeat(zc[:, None], nr, 1).ravel()],
                      p=np.inf)
    d_s = d_s.reshape(nz, nr)
    interior = inside & (d_s > 3 * h)
    spread = (fmax - fmin)[interior]
    info['ik_spread_cells_max'] = float(spread.max()) if spread.size else None
    info['ik_spread_cells_median'] = float(np.median(spread)) if spread.size else None
    info['ik_spread_cells_frac_gt_1e-6'] = float((spread > 1e-6).mean()) if spread.size else None

    print('  stage singular done', time.time() - t_start, flush=True)
    # ---- squares
    def continuous_square(goodmask, Opts, label):
        """Largest axis-aligned square with centre in goodmask and no obstacle
        inside (Chebyshev distance), limited by z axis."""
        tree = cKDTree(Opts)
        iz_, ir_ = np.nonzero(goodmask)
        if len(iz_) == 0:
            return None
        C = np.c_[rc[ir_], zc[iz_]]
        d, _ = tree.query(C, p=np.inf)
        half = np.minimum(d, C[:, 0])
        order = np.argsort(-half)[:8]
        def negf(c):
            dd, _ = tree.query(c, p=np.inf)
            return -min(dd, c[0])
        best = None
        for o in order:
            c0 = C[o]
            # local grid refine then Nelder-Mead
            u = np.linspace(-h, h, 9)
            A_, B_ = np.meshgrid(u, u)
            CC = np.c_[c0[0] + A_.ravel(), c0[1] + B_.ravel()]
            dd, _ = tree.query(CC, p=np.inf)
            hh = np.minimum(dd, CC[:, 0])
            c1 = CC[np.argmax(hh)]
            r_ = minimize(negf, c1, method='Nelder-Mead',
                          options=dict(xatol=1e-7 * rho_max, fatol=1e-9 * rho_max, maxiter=600,
                                       initial_simplex=[c1, c1 + np.array([h / 4, 0.0]), c1 + np.array([0.0, h / 4])]))
            val = -r_.fun
            if best is None or val > best[0]:
                best = (val, r_.x.copy())
        half, c = best
        # which obstacle limits
        return dict(edge=2 * half, center=[float(c[0]), float(c[1])])

    reg_mask = inside & ~sing
    # RDW: obstacles = singular points + k^-1=kmin contour of the centre field
    def kmin_contour(Fg, rcg, zcg, hg):
        cg2 = contourpy.contour_generator(x=rcg, y=zcg, z=np.ma.masked_invalid(Fg),
                                          line_type='Separate')
        ls = cg2.lines(KMIN)
        pp = [densify(L_, hg / 100) for L_ in ls if len(L_) > 0]
        return np.vstack(pp) if pp else np.zeros((0, 2))
    Ck = kmin_contour(F, rc, zc, h)
    rdw_mask = reg_mask & (F > KMIN)
    res = {}
    reg = continuous_square(reg_mask, Sp, 'reg')
    rdw = continuous_square(rdw_mask, np.vstack([Sp, Ck]) if len(Ck) else Sp, 'rdw')
    # coarse (2h) versions for error estimate: subsampled centre grid
    F2 = F[::2, ::2]
    Ck2 = kmin_contour(F2, rc[::2], zc[::2], 2 * h)
    rdw2 = continuous_square(rdw_mask, np.vstack([Sp, Ck2]) if len(Ck2) else Sp, 'rdw2')
    # discrete DP
    n_reg, bi, bj = largest_square_dp(reg_mask)
    reg_dp = dict(edge=n_reg * h, center=[float((bj + 1 - n_reg / 2) * h), float(-Z + (bi + 1 - n_reg / 2) * h)])
    n_rdw, bi, bj = largest_square_dp(rdw_mask)
    rdw_dp = dict(edge=n_rdw * h, center=[float((bj + 1 - n_rdw / 2) * h), float(-Z + (bi + 1 - n_rdw / 2) * h)])
    info['h'] = h
    info['grid'] = [nz, nr]
    info['regular_dp'] = reg_dp
    info['rdw_dp'] = rdw_dp
    info['rdw_continuous_2h'] = rdw2
    info['regular_continuous'] = reg
    info['rdw_continuous'] = rdw
    print('  stage squares done', time.time() - t_start, flush=True)
    # ---- verification with independent multi-seed IK
    if verify:
        for key, sq in (('regular', reg), ('rdw', rdw)):
            if sq is None or sq['edge'] <= 0:
                continue
            out = {}
            for fac in (0.999, 1.01):
                P = square_points(np.array(sq['center']), sq['edge'] * fac)
                sols = ik_multiseed(rob, P)
                ns = np.array([len(s) for s in sols])
                fv = np.array([s[:, 2].max() if len(s) else np.nan for s in sols])
                dmin = np.array([np.abs(s[:, 3]).min() / scale if len(s) else 0 for s in sols])
                out[str(fac)] = dict(min_fmax=float(np.nanmin(fv)) if np.isfinite(fv).any() else None,
                                     nsol_values=sorted(set(ns.tolist())),
                                     min_absdet_rel=float(dmin.min()),
                                     n_pts=len(P))
            info['verify_' + key] = out
    if spread_check:
        rng = np.random.default_rng(123)
        iz_, ir_ = np.nonzero(interior)
        pick = rng.choice(len(iz_), size=min(15, len(iz_)), replace=False)
        P = np.c_[rc[ir_[pick]] + rng.uniform(-h / 2, h / 2, len(pick)),
                  zc[iz_[pick]] + rng.uniform(-h / 2, h / 2, len(pick))]
        sols = ik_multiseed(rob, P, G=40)
        rows = []
        for pt, s in zip(P, sols, strict=False):
            rows.append(dict(pt=[float(pt[0]), float(pt[1])], nsol=len(s),
                             k=[float(x) for x in s[:, 2]] if len(s) else [],
                             spread=float(s[:, 2].max() - s[:, 2].min()) if len(s) else None))
        info['ik_spread_random_points'] = rows
        info['ik_spread_random_max'] = float(max(r_['spread'] for r_ in rows if r_['spread'] is not None))
    # boundary-cell IK spot check: cells adjacent to outside
    rng = np.random.default_rng(5)
    shifted = [np.roll(inside, s, a) for s in (1, -1) for a in (0, 1)]
    edge_in = inside & ~(shifted[0] & shifted[1] & shifted[2] & shifted[3])
    edge_out = ~inside & (shifted[0] | shifted[1] | shifted[2] | shifted[3])
    chk = {}
    for nm, msk in (('boundary_inside_cells', edge_in), ('boundary_outside_cells', edge_out)):
        iz_, ir_ = np.nonzero(msk)
        pick = rng.choice(len(iz_), size=min(40, len(iz_)), replace=False)
        P = np.c_[rc[ir_[pick]], zc[iz_[pick]]]
        sols = ik_multiseed(rob, P, G=40)
        ns = np.array([len(s) for s in sols])
        fv = np.array([s[:, 2].max() if len(s) else np.nan for s in sols])
        diff = np.abs(fv - F[iz_[pick], ir_[pick]])
        chk[nm] = dict(n=len(P), n_with_solution=int((ns > 0).sum()),
                       max_abs_f_diff=float(np.nanmax(diff)) if np.isfinite(diff).any() else None)
    info['boundary_ik_check'] = chk
    info['time_s'] = time.time() - t_start
    # keep fields for plotting
    np.savez_compressed(f'{OUT}/field_{name}.npz', F=F, fmin=np.where(inside, fmin, np.nan),
                        rc=rc, zc=zc, Sp=Sp[::5], Ck=Ck)
    return info


def designs():
    D = {
        'fig4-C': dict(r2=1, d4=1.5),
        'fig12-B1': dict(d3=4, d4=2.2),
        'fig12-C': dict(r2=4, d4=4),
        'fig12-E': dict(d2=4, d4=4),
        'fig12-G': dict(d3=4, d4=2.5, r3=1),
        'fig12-H': dict(r2=4, d4=4, r3=1),
    }
    rng = np.random.default_rng(7)
    for k in range(4):
        v = rng.uniform(0, 3, size=4)
        d4 = rng.uniform(0.5, 3)
        D[f'random{k}'] = dict(d2=float(v[0]), d3=float(v[1]), r2=float(v[2]), r3=float(v[3]), d4=float(d4))
    return D


#: B1's best d3 / d4: 1.632 is the answer of ``orthorobots optimize --family d3,d4 --json`` (d3 = 1.6318 d4, the
#: README's table); 1.59 is the peak of eta over d3 / d4 in a scan of ``orthorobots analyze --d3 Q --d4 1`` (Q in
#: 1.50..1.70 by 0.01, then 1.584..1.596 by 0.001). Inputs of the designs below, not results of this script.
G_RAY_RATIOS = (1.632, 1.59)
G_RAY_SCALES = (2, 4, 8, 16)


def g_ray():
    """Type-G designs d3 = q s, d4 = s, r3 = 1 (s = 2, 4, 8, 16) on the ray towards the type-B1 design d3 = q,
    d4 = 1 (r3 = 0), for each ratio q of ``G_RAY_RATIOS``, and that B1 design (docs/method.md, point 8)."""
    D = {}
    for q in G_RAY_RATIOS:
        D[f'B1-q{q}'] = dict(d3=q, d4=1.0)
        for s in G_RAY_SCALES:
            D[f'G-q{q}-s{s}'] = dict(d3=q * s, d4=float(s), r3=1.0)
    return D


#: The named sets of designs: their designs, the summary file they are kept in, and what it says they are.
SETS = {
    'paper': (designs, REFERENCE, 'the six presets of the paper and four random designs'),
    'g-ray': (g_ray, REFERENCE.with_name('reference_g_ray.json'),
              'type-G designs d3 = q s, d4 = s, r3 = 1 on the ray towards the type-B1 design d3 = q, d4 = 1 '
              '(docs/method.md, Differences from the paper, point 8)'),
}
LENGTH_NAMES = ('d2', 'd3', 'r2', 'r3', 'd4')


def parse_lengths(text):
    """``NAME=d2,d3,r2,r3,d4`` -> (NAME, dict of the five lengths); ValueError saying what is allowed."""
    name, sep, values = text.partition('=')
    parts = values.split(',')
    if not sep or not name or len(parts) != 5:
        raise ValueError(f'{text!r} is not NAME=d2,d3,r2,r3,d4 (a name and five comma-separated lengths)')
    try:
        lengths = [float(v) for v in parts]
    except ValueError:
        raise ValueError(f'{text!r}: the lengths must be numbers') from None
    if not all(np.isfinite(v) and v >= 0 for v in lengths) or lengths[4] <= 0:
        raise ValueError(f'{text!r}: the lengths must be finite and >= 0, and d4 > 0')
    return name, dict(zip(LENGTH_NAMES, lengths, strict=True))


def self_checks():
    """Jacobian vs central FD of full FK (theta1 != 0), k^-1 invariance in theta1."""
    rng = np.random.default_rng(1)
    rob = Robot(d2=1.3, d3=0.7, r2=0.4, r3=1.1, d4=0.9)
    th = rng.uniform(-np.pi, np.pi, (20, 3))
    errs, kd = [], []
    for t in th:
        Jfd = np.zeros((3, 3))
        for c in range(3):
            e = np.zeros(3)
            e[c] = 1e-6
            pp = rob.fk_full(*[np.array([x]) for x in t + e])[0]
            pm = rob.fk_full(*[np.array([x]) for x in t - e])[0]
            Jfd[:, c] = (pp - pm) / 2e-6
        _, J0 = rob.fk_jac(np.array([t[1]]), np.array([t[2]]))
        c1, s1 = np.cos(t[0]), np.sin(t[0])
        Rz1 = np.array([[c1, -s1, 0], [s1, c1, 0], [0, 0, 1]])
        errs.append(np.abs(Rz1 @ J0[0] - Jfd).max())
        kd.append(abs(kinv(J0)[0] - kinv(Jfd[None])[0]))
    # fig4-C boundary check
    rob = Robot(r2=1, d4=1.5)
    g = np.linspace(-np.pi, np.pi, 300)
    A, B = np.meshgrid(g, g)
    p, _ = rob.fk_jac(A.ravel(), B.ravel())
    rho = np.hypot(p[:, 0], p[:, 1])
    z = p[:, 2]
    outer = np.hypot(rho - 1, z) - 1.5
    inner = np.hypot(rho + 1, z) - 1.5
    return dict(jac_fd_maxerr=float(max(errs)), kinv_theta1_invariance_maxdiff=float(max(kd)),
                fig4C_max_outer_violation=float(outer.max()), fig4C_min_inner_margin=float(inner.min()),
                fig4C_rho_max_samples=float(rho.max()))


def reference_entry(info: dict) -> dict:
    """The summary of one design kept in tests/reference_crosscheck.json (error bars: h / 20, h = rho_max / 400)."""
    rho_max = info['rho_max']
    err = rho_max / 8000
    reg, rdw = info['regular_continuous'], info['rdw_continuous']
    rdw_edge = rdw['edge'] if rdw else 0.0
    return {'design': {k: float(info['params'][k]) for k in ('d2', 'd3', 'r2', 'r3', 'd4')}, 'rho_max': rho_max,
            'regular_edge': reg['edge'] if reg else 0.0, 'regular_edge_err': err, 'rdw_edge': rdw_edge,
            'rdw_edge_err': err, 'eta': rdw_edge / rho_max, 'eta_err': err / rho_max}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    parser.add_argument('--set', default='paper', choices=sorted(SETS),
                        help='the named set of designs: ' + '; '.join(f'{k}: {v[2]} (kept in tests/{v[1].name})'
                                                                      for k, v in SETS.items()) + ' (default paper)')
    parser.add_argument('--lengths', action='append', default=None, metavar='NAME=d2,d3,r2,r3,d4',
                        help='compute this design instead of a named set (repeatable; needs --out)')
    parser.add_argument('--designs', nargs='*', default=None, help='designs to compute (default: all of the set)')
    parser.add_argument('--out', default=None, help='summary JSON to write (default: the set\'s file in tests/)')
    parser.add_argument('--check', metavar='NAME', default=None,
                        help='compute one design and compare it with the committed summary (exit 1 if it differs)')
    parser.add_argument('--joint-grid', type=int, default=int(os.environ.get('NJ', 2000)),
                        help='joint samples per axis (default 2000, the committed values)')
    args = parser.parse_args(argv)
    global OUT
    make, committed, _ = SETS[args.set]
    if args.lengths:
        if args.out is None:
            parser.error('--lengths: give --out (the summary files in tests/ hold the named sets only)')
        D = {}
        for text in args.lengths:
            try:
                name, prm = parse_lengths(text)
            except ValueError as exc:
                parser.error(f'--lengths: {exc}')
            if name in D:
                parser.error(f'--lengths: the name {name!r} is given twice')
            D[name] = prm
    else:
        D = make()
    out = Path(args.out) if args.out is not None else committed
    if args.check is not None:
        if args.check not in D:
            parser.error(f'--check: unknown design {args.check!r}; one of {", ".join(D)}')
        temporary = 'CROSSCHECK_OUT' not in os.environ  # a check leaves nothing behind
        if temporary:
            import tempfile
            OUT = tempfile.mkdtemp(prefix='crosscheck-')
        try:
            info = analyse(args.check, Robot(**D[args.check]), N=args.joint_grid, NCELL=400, verify=False)
        finally:
            if temporary:
                import shutil
                shutil.rmtree(OUT, ignore_errors=True)
        got = reference_entry(info)
        want = json.loads(out.read_text())['designs'][args.check]
        # Within the committed error bars (rho_max to 1e-9): the committed file comes from a full run (--out).
        tolerance = {'rho_max': 1e-9 * want['rho_max'], 'regular_edge': want['regular_edge_err'],
                     'rdw_edge': want['rdw_edge_err'], 'eta': want['eta_err']}
        bad = [k for k, tol in tolerance.items() if not abs(float(got[k]) - want[k]) <= tol]
        for k, tol in tolerance.items():
            print(f'{args.check} {k}: computed {float(got[k])!r}, committed {want[k]!r} (tolerance {tol:.3g})')
        print('check:', 'FAILED ' + ', '.join(bad) if bad else 'passed (within the committed error bars)')
        return 1 if bad else 0
    os.makedirs(OUT, exist_ok=True)
    # the raw results of the paper set keep their old name; another set's (or --lengths') are named after its summary
    default = args.set == 'paper' and not args.lengths
    raw_path = Path(OUT) / ('raw_results.json' if default else f'raw_results_{out.stem}.json')
    results = json.loads(raw_path.read_text()) if raw_path.exists() else {'method': __doc__, 'kmin': KMIN,
                                                                           'NCELL': 400}
    results['self_checks'] = self_checks()
    print(results['self_checks'], flush=True)
    for name, prm in D.items():
        if args.designs and name not in args.designs:
            continue
        if name in results and results[name]['params'] == {k: float(prm.get(k, 0.0)) for k in LENGTH_NAMES}:
            continue  # computed by an earlier run (a run can be resumed)
        info = analyse(name, Robot(**prm), N=args.joint_grid, NCELL=400, verify=True,
                       spread_check=name.startswith('fig12'))
        info['N_joint'] = args.joint_grid
        results[name] = info
        print(name, json.dumps({k: info[k] for k in ('rho_max', 'regular_continuous', 'rdw_continuous',
                                                      'regular_dp', 'rdw_dp', 'rdw_continuous_2h', 'time_s')}),
              flush=True)
        raw_path.write_text(json.dumps(results, indent=1, default=float))
    results['total_time_s'] = time.time() - T0
    raw_path.write_text(json.dumps(results, indent=1, default=float))
    summary = {'source': SOURCE, 'kmin': KMIN}
    if not default:
        summary['set'] = ('the designs given by --lengths' if args.lengths else SETS[args.set][2])
    summary['designs'] = {name: reference_entry(results[name]) for name in D if name in results}
    out.write_text(json.dumps(summary, indent=1) + '\n')
    print('wrote', out)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

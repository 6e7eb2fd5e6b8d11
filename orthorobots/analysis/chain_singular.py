"""Singular curves of a robot chain (:class:`~orthorobots.analysis.chain.Chain`), traced numerically.

``det J`` is sampled on a joint grid over the allowed box, its zero level is traced by marching squares (contourpy),
and every vertex is projected onto ``det J = 0`` by Newton steps along the gradient; segments whose images are farther
apart than the target spacing are subdivided and projected again. Double zeros (``det J`` touches 0 without changing
sign, like the ``c3^2`` factor of type C) are traced as the zero contours of the partial derivatives along which
``det J`` and its gradient vanish. With joint limits the images of the edges of the allowed box are added to the
obstacles: crossing them changes the number of solutions just as a singular curve does.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import contourpy
import numpy as np

from orthorobots.analysis.singular import SingularCurves, det_gradient, project_onto_singular

if TYPE_CHECKING:
    from orthorobots.analysis.chain import Chain

__all__ = ["chain_singular_curves"]


def _gradient(chain: Chain, t2, t3):
    return det_gradient(chain.det, t2, t3)


def _project(chain: Chain, t2, t3, steps: int = 8):
    return project_onto_singular(chain.det, t2, t3, steps)


def _densify(chain: Chain, a2, a3, spacing: float, steps: int, rounds: int = 8, most: int = 64):
    """Subdivide a projected polyline until consecutive images are at most ``spacing`` apart."""
    for _ in range(rounds):
        rho, z = chain.section_point(a2, a3)
        gap = np.hypot(np.diff(rho), np.diff(z))
        k = np.clip(np.ceil(gap / spacing), 1, most).astype(int)
        if k.max() == 1:
            break
        t = np.concatenate([np.arange(j) / j for j in k] + [[0.0]])
        start = np.concatenate([np.repeat(np.arange(len(k)), k), [len(k)]])
        nxt = np.minimum(start + 1, len(a2) - 1)
        a2 = a2[start] + t * (a2[nxt] - a2[start])
        a3 = a3[start] + t * (a3[nxt] - a3[start])
        a2, a3 = _project(chain, a2, a3, steps)
    return a2, a3


def chain_singular_curves(chain: Chain, spacing: float, grid: int = 257) -> SingularCurves:
    """Singular curves of the chain (points at most about ``spacing`` apart in the section) plus, with joint limits,
    the images of the edges of the joint box (branch labels after those of the curves).

    Sign-changing zeros of ``det J`` are traced as the zero contour of ``det J`` on a joint grid; double zeros
    (``det J`` touches 0 without changing sign, like the ``c3^2`` factor of type C) as the zero contours of its
    partial derivatives along which ``det J`` and its gradient vanish.  Every vertex is projected onto
    ``det J = 0`` by Newton steps along the gradient.
    """
    # An unlimited joint's grid overlaps a full turn by a margin, shifted by an irrational fraction of a step, so that
    # zeros on special angles (theta = pi: a folded elbow) are neither on the grid's edge nor on its nodes.
    ranges = []
    for k, (lo, hi) in enumerate(chain.box):
        if chain.limits[k + 1] is None:
            shift = (np.sqrt(5.0) - 1.0) / 2.0 * (hi - lo) / grid
            lo, hi = lo - 0.05 + shift, hi + 0.05 + shift
        ranges.append(np.linspace(lo, hi, grid))
    g2, g3 = ranges
    mesh2, mesh3 = np.meshgrid(g2, g3)
    det = chain.det(mesh2, mesh3)
    scale_det = max(float(np.abs(det).max()), 1e-300)
    d3, d2 = np.gradient(det, g3, g2)  # axis 0 is theta3, axis 1 is theta2
    scale_grad = max(float(np.hypot(d2, d3).max()), 1e-300)
    step = max(g2[1] - g2[0], g3[1] - g3[0])
    pieces = []  # (theta2, theta3) runs of singular points

    def contour(values):
        generator = contourpy.contour_generator(x=g2, y=g3, z=values, line_type=contourpy.LineType.Separate)
        return [line for line in generator.lines(0.0) if len(line) >= 2]

    def keep(a2, a3, good):
        w2, w3 = chain.wrap(a2, a3)
        a2 = w2 if chain.limits[1] is None else a2
        a3 = w3 if chain.limits[2] is None else a3
        good = good & chain.allowed(a2, a3)
        cut = np.flatnonzero(~good)
        for piece in np.split(np.arange(len(a2)), cut):
            piece = piece[good[piece]]
            if len(piece):
                pieces.append((a2[piece], a3[piece]))

    for line in contour(det):
        a2, a3 = _project(chain, line[:, 0], line[:, 1])
        a2, a3 = _densify(chain, a2, a3, spacing, steps=8)
        keep(a2, a3, np.abs(chain.det(a2, a3)) <= 1e-9 * scale_det)
    for derivative in (d2, d3):
        for line in contour(derivative):
            near = np.abs(chain.det(line[:, 0], line[:, 1])) <= 1e-2 * scale_det
            if not near.any():
                continue
            a2, a3 = _project(chain, line[:, 0], line[:, 1], steps=60)
            moved = np.hypot(a2 - line[:, 0], a3 - line[:, 1])
            gr2, gr3 = _gradient(chain, a2, a3)
            double = (near & (moved <= 2 * step) & (np.abs(chain.det(a2, a3)) <= 1e-9 * scale_det)
                      & (np.hypot(gr2, gr3) <= 1e-4 * scale_grad))
            if double.sum() < 2:
                continue
            for run in np.split(np.arange(len(a2)), np.flatnonzero(~double)):
                run = run[double[run]]
                if len(run) < 2:
                    continue
                b2, b3 = _densify(chain, a2[run], a3[run], spacing, steps=60)
                gr2, gr3 = _gradient(chain, b2, b3)
                keep(b2, b3, (np.abs(chain.det(b2, b3)) <= 1e-9 * scale_det)
                     & (np.hypot(gr2, gr3) <= 1e-4 * scale_grad))
    theta2 = [p[0] for p in pieces]
    theta3 = [p[1] for p in pieces]
    branch = [np.full(len(p[0]), k) for k, p in enumerate(pieces)]
    label = len(pieces)
    edges = []
    speed = max(chain.length_scale, 1e-9)
    for k, (lo, hi) in enumerate(chain.box):
        if chain.limits[k + 1] is None:
            continue
        other = chain.box[1 - k]
        count = int(np.ceil((other[1] - other[0]) * speed / spacing)) + 2
        run = np.linspace(other[0], other[1], count)
        for edge in (lo, hi):
            fixed = np.full(count, edge)
            edges.append((fixed, run) if k == 0 else (run, fixed))
    for e2, e3 in edges:
        theta2.append(e2)
        theta3.append(e3)
        branch.append(np.full(len(e2), label))
        label += 1
    if not theta2:
        empty = np.empty(0)
        return SingularCurves(theta2=empty, theta3=empty, rho=empty, z=empty, branch=np.empty(0, int), spacing=0.0)
    theta2, theta3, branch = map(np.concatenate, (theta2, theta3, branch))
    rho, z = chain.section_point(theta2, theta3)
    steps = np.hypot(np.diff(rho), np.diff(z))
    # Gaps next to the first axis do not count: the axis rho = 0 is an obstacle of every square search itself.
    counted = (np.diff(branch) == 0) & (np.minimum(rho[:-1], rho[1:]) > steps) & (steps <= 4 * spacing)
    achieved = float(np.max(steps[counted], initial=0.0))
    return SingularCurves(theta2=theta2, theta3=theta3, rho=rho, z=z, branch=branch, spacing=achieved)

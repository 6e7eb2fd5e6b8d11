"""Which posture is dextrous: the RDW under the fixed-posture rule.

The paper takes a point's ``k^-1`` as the largest over its IK solutions (rule ``"any"``).  A robot that moves inside
a singularity-free square keeps one IK branch: it cannot switch to another solution without crossing a singularity.
Rule ``"fixed"`` asks for the largest singularity-free square over which ONE branch keeps ``k^-1 > kmin``.

Branches are the *aspects*: connected components of ``det J != 0`` on the joint torus (or the joint box of a
limited chain), found on a joint grid (sign of ``det J``, components labelled with wrap-around).  For a non-cuspidal
manipulator (the five types, and any design with ``d2 = 0``) each aspect maps one-to-one onto its image, so an IK
branch over a square is the aspect that contains it.  A section point's solution is assigned to the aspect of the
nearest grid node with the same sign of ``det J``.  For each aspect ``A`` the field ``F_A`` (``k^-1`` of the node's
solution in ``A``, 0 where there is none) is searched exactly as the paper's rule searches the largest ``k^-1``: the
largest square avoiding the singular points and the level curve ``F_A = kmin`` with its centre where
``F_A > kmin``, then made conservative by exact evaluations on its boundary and inside (:func:`branch_score`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from orthorobots.analysis.section import HalfSection, PointConditioning
from orthorobots.robot.conditioning import inverse_condition

__all__ = ["POSTURES", "Aspects", "aspect_table", "aspects", "branch_fields", "branch_singular", "fixed_rdw"]

POSTURES = ("any", "fixed")
#: Irrational shift of the joint grid, so that no node sits on a special angle (a whole line of singularities).
_SHIFT = (np.sqrt(5.0) - 1.0) / 2.0


@dataclass(frozen=True)
class Aspects:
    """Connected components of ``det J != 0`` on a joint grid.

    Attributes
    ----------
    theta2, theta3 : numpy.ndarray
        Grid axes (node centres).
    labels : numpy.ndarray of int, shape (n3, n2)
        Aspect of each node (1, 2, ...; 0 where ``det J`` is 0 at the node).
    sign : dict of int to int
        Sign of ``det J`` on each aspect.
    periodic : tuple of bool
        Whether theta2, theta3 wrap around (unlimited joints).
    """

    theta2: np.ndarray
    theta3: np.ndarray
    labels: np.ndarray
    sign: dict
    periodic: tuple[bool, bool]

    def lookup(self, theta2, theta3, det_sign) -> np.ndarray:
        """Aspect of configurations: the nearest node with the same sign of ``det J`` (0 when none within a node)."""
        theta2, theta3 = np.ravel(theta2), np.ravel(theta3)
        det_sign = np.ravel(det_sign)
        n3, n2 = self.labels.shape
        out = np.zeros(len(theta2), dtype=int)
        best = np.full(len(theta2), np.inf)
        steps = (self.theta2[1] - self.theta2[0], self.theta3[1] - self.theta3[0])
        f2 = (theta2 - self.theta2[0]) / steps[0]
        f3 = (theta3 - self.theta3[0]) / steps[1]
        c2, c3 = np.rint(f2).astype(int), np.rint(f3).astype(int)
        signs = np.zeros(self.labels.max() + 1, dtype=int)
        for k, v in self.sign.items():
            signs[k] = v
        for d3 in (0, -1, 1):
            for d2 in (0, -1, 1):
                i2, i3 = c2 + d2, c3 + d3
                i2 = np.mod(i2, n2) if self.periodic[0] else np.clip(i2, 0, n2 - 1)
                i3 = np.mod(i3, n3) if self.periodic[1] else np.clip(i3, 0, n3 - 1)
                lab = self.labels[i3, i2]
                dist = np.hypot(f2 - (c2 + d2), f3 - (c3 + d3))
                ok = (lab > 0) & (signs[lab] == det_sign) & (dist < best)
                out[ok], best[ok] = lab[ok], dist[ok]
        return out


def _components(sign: np.ndarray, periodic: tuple[bool, bool]) -> np.ndarray:
    """Labels 1..m of the 4-connected components of equal non-zero ``sign`` (0 where ``sign`` is 0), joined across
    the wrapped edges of the periodic axes (axis 1 is theta2, axis 0 theta3); the components with sign +1 come first,
    each group in the raster order of its first cell (the numbering of ``scipy.ndimage.label`` per sign, which the
    tests compare with).

    Union-find on arrays: every edge between equal signs hooks the larger root under the smaller, then pointer
    jumping flattens the trees; a few rounds for a torus grid.
    """
    index = np.arange(sign.size).reshape(sign.shape)
    pairs = [(index[:, :-1], index[:, 1:]), (index[:-1, :], index[1:, :])]
    if periodic[0]:
        pairs.append((index[:, -1], index[:, 0]))
    if periodic[1]:
        pairs.append((index[-1, :], index[0, :]))
    flat = sign.ravel()
    u = np.concatenate([a.ravel() for a, _ in pairs])
    v = np.concatenate([b.ravel() for _, b in pairs])
    keep = (flat[u] == flat[v]) & (flat[u] != 0)
    u, v = u[keep], v[keep]
    parent = np.arange(sign.size)
    while True:
        ru, rv = parent[u], parent[v]
        differ = ru != rv
        if not differ.any():
            break
        np.minimum.at(parent, np.maximum(ru, rv)[differ], np.minimum(ru, rv)[differ])
        while True:
            jumped = parent[parent]
            if np.array_equal(jumped, parent):
                break
            parent = jumped
    labels = np.zeros(sign.size, dtype=int)
    count = 0
    for s in (1, -1):
        cells = np.flatnonzero(flat == s)
        roots, inverse = np.unique(parent[cells], return_inverse=True)  # the root is the component's first cell
        labels[cells] = inverse + 1 + count
        count += len(roots)
    return labels.reshape(sign.shape)


def aspects(workspace, n: int = 256) -> Aspects:
    """The aspects of ``workspace`` on an ``n x n`` joint grid (see the module notes)."""
    box = np.asarray(getattr(workspace, "box", [[-np.pi, np.pi], [-np.pi, np.pi]]), dtype=float)
    limits = getattr(workspace, "limits", (None, None, None))
    periodic = (limits[1] is None, limits[2] is None)
    axes = []
    for k in range(2):
        lo, hi = box[k]
        if periodic[k]:
            axes.append(lo + (np.arange(n) + _SHIFT) * (hi - lo) / n)
        else:
            axes.append(np.linspace(lo, hi, n))
    g2, g3 = np.meshgrid(*axes)
    sign = np.sign(np.reshape(workspace.det(g2.ravel(), g3.ravel()), g2.shape)).astype(int)
    labels = _components(sign, periodic)
    signs = {}
    for k in range(1, labels.max() + 1):
        where = np.flatnonzero(labels.ravel() == k)
        if len(where):
            signs[k] = int(sign.ravel()[where[0]])
    return Aspects(theta2=axes[0], theta3=axes[1], labels=labels, sign=signs, periodic=periodic)


def aspect_table(workspace, section: HalfSection) -> Aspects:
    """The aspects of ``workspace`` on the joint grid the fixed-posture RDW of ``section`` uses: four joint nodes per
    section step across the reach, 128 to 1024 per axis."""
    return aspects(workspace, n=int(np.clip(4 * (len(section.rho) - 1), 128, 1024)))


def solution_aspects(workspace, table: Aspects, cond: PointConditioning) -> np.ndarray:
    """The aspect of every IK solution of ``cond``: ``(n, 4)``, 0 for missing solutions."""
    valid = np.isfinite(cond.theta2)
    out = np.zeros(cond.theta2.shape, dtype=int)
    if valid.any():
        t2, t3 = cond.theta2[valid], cond.theta3[valid]
        out[valid] = table.lookup(t2, t3, np.sign(workspace.det(t2, t3)).astype(int))
    return out


def branch_fields(section: HalfSection, cond: PointConditioning, owner: np.ndarray) -> dict[int, np.ndarray]:
    """``F_A`` on the section grid for every aspect ``A`` that reaches a node: ``k^-1`` of the node's solution in
    ``A`` (the largest if several), 0 where ``A`` has none."""
    fields = {}
    kinv = np.where(np.isfinite(cond.kinv), cond.kinv, -1.0)
    for a in np.unique(owner[owner > 0]):
        value = np.where(owner == a, kinv, -1.0).max(axis=1)
        fields[int(a)] = np.maximum(value, 0.0).reshape(section.count.shape)
    return fields


def branch_score(workspace, table: Aspects, aspect: int):
    """``score(rho, z)``: ``k^-1`` of each point's IK solution in ``aspect`` (0 when it has none there)."""
    from orthorobots.analysis.section import point_conditioning

    def score(rho, z) -> np.ndarray:
        cond = point_conditioning(workspace, rho, z)
        owner = solution_aspects(workspace, table, cond)
        kinv = np.where((owner == aspect) & np.isfinite(cond.kinv), cond.kinv, 0.0)
        return kinv.max(axis=1)

    return score


def branch_singular(workspace, table: Aspects, singular, aspect: int) -> np.ndarray:
    """Which singular points belong to ``aspect``: ``(n,)`` booleans over ``singular.points``, True where a
    configuration of the branch is singular there (the aspect lies on one side of the singular configuration, or on
    both).

    The sides are probed one and a half and three joint-grid steps away (the farther probes for crossings of
    singular curves), along the gradient of ``det J`` and along both joint axes (the gradient vanishes on a double
    zero, e.g. ``cos^2 theta3`` of type C).
    """
    from orthorobots.analysis.singular import det_gradient

    t2, t3 = np.asarray(singular.theta2, dtype=float), np.asarray(singular.theta3, dtype=float)
    g2, g3 = det_gradient(workspace.det, t2, t3)
    norm = np.hypot(g2, g3)
    norm = np.where(norm > 0, norm, np.inf)
    step = table.theta2[1] - table.theta2[0]
    mine = np.zeros(len(t2), dtype=bool)
    one, zero = np.ones_like(t2), np.zeros_like(t2)
    for u2, u3 in ((g2 / norm, g3 / norm), (one, zero), (zero, one)):
        for sign in (1.5, -1.5, 3.0, -3.0):
            p2, p3 = t2 + sign * step * u2, t3 + sign * step * u3
            mine |= table.lookup(p2, p3, np.sign(workspace.det(p2, p3)).astype(int)) == int(aspect)
    return mine


def branch_at(workspace, table: Aspects, aspect: int, rho: float, z: float) -> dict:
    """The configuration of ``aspect`` that reaches ``(rho, z)``: theta2, theta3, the sign of det J, k^-1."""
    from orthorobots.analysis.section import point_conditioning

    cond = point_conditioning(workspace, [rho], [z])
    owner = solution_aspects(workspace, table, cond)[0]
    hits = np.flatnonzero(owner == aspect)
    if not len(hits):
        return {"aspect": aspect, "det_sign": table.sign.get(aspect, 0)}
    k = hits[int(np.argmax(cond.kinv[0, hits]))]
    t2, t3 = float(cond.theta2[0, k]), float(cond.theta3[0, k])
    jac = workspace.jacobians([t2], [t3])
    return {"aspect": aspect, "det_sign": table.sign.get(aspect, 0), "theta2": t2, "theta3": t3,
            "kinv": float(inverse_condition(jac)[0])}


def fixed_rdw(workspace, section: HalfSection, singular, kmin: float, tol: float):
    """The RDW under the fixed-posture rule and its branch: the largest of the squares of the aspects' fields
    (:func:`branch_fields`, searched by :func:`~orthorobots.analysis.rdw.rdw_global`), each made conservative with
    its own branch's ``k^-1`` (:func:`branch_score`).

    Returns
    -------
    square : Square
        Empty (:data:`~orthorobots.analysis.rdw.EMPTY`) when no aspect has one.
    branch : dict or None
        :func:`branch_at` the square's centre, None for an empty square.
    table : Aspects
        The aspects of the joint grid searched (:func:`aspect_table`).
    """
    from orthorobots.analysis.rdw import EMPTY, polish_rdw, rdw_global

    table = aspect_table(workspace, section)
    owner = solution_aspects(workspace, table, section.solutions)
    candidates = []
    for aspect, values in branch_fields(section, section.solutions, owner).items():
        square = rdw_global(section, singular, kmin, tol, field=values)
        if square.edge > 0:
            candidates.append((square.edge, aspect, square))
    best, best_aspect = EMPTY, None
    for edge, aspect, square in sorted(candidates, key=lambda c: -c[0]):
        if edge <= best.edge:
            break
        polished = polish_rdw(workspace, square, kmin, singular, score=branch_score(workspace, table, aspect))
        if polished.edge > best.edge:
            best, best_aspect = polished, aspect
    if best_aspect is None:
        return best, None, table
    return best, branch_at(workspace, table, best_aspect, *best.center), table

"""Singular curves: ``det J = 0`` in joint space ``(theta2, theta3)`` and their images in the half-section.

For fixed theta3, ``det J / (-d4) = A c2 + B s2 + C`` with ``A = (c3 r2 - d3 s3) u``, ``B = (c3 r2 - d3 s3) r3``,
``C = -d2 s3 u`` and ``u = d3 + d4 c3``: each theta3 gives its theta2 in closed form (two branches).  The theta3
samples are refined adaptively until consecutive points of a branch are closer than ``spacing`` in the section, and
turning points (where the two branches meet) are located by bisection.  Values of theta3 at which det J vanishes for
every theta2 (whole lines of singular configurations) are found analytically and sampled along theta2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from orthorobots import engine
from orthorobots._tolerances import TINY
from orthorobots.analysis.squares import Obstacles
from orthorobots.exceptions import InvalidParameter
from orthorobots.robot._rows import clip, safe_divide, wrap_angle
from orthorobots.robot.design import Design

__all__ = ["SingularCurves", "det_gradient", "det_theta2_coefficients", "project_onto_singular", "singular_curves"]

#: Below this ``|(A, B)|`` (relative to the squared length scale) det J does not depend on theta2 at that theta3.
DEGENERATE = 1e-14
#: ``|A|, |B|, |C|`` below this (relative to the squared length scale): det J vanishes for every theta2, a whole line
#: of singular configurations.
LINE_TOL = 1e-12
#: A design whose length scale is 1 within this is traced as it is (others are traced normalised, then scaled).
UNIT_SCALE_TOL = 1e-12
#: Intervals of theta3 narrower than this (radians) are not split again.
MIN_INTERVAL = 1e-12
#: An interval with a turning point is cut into this many parts (locating it takes several levels).
TURNING_SPLIT = 16
#: An interval whose points are ``g`` apart is cut into about ``SPLIT_DENSITY g / spacing`` parts, within
#: :data:`SPLIT_RANGE`.
SPLIT_DENSITY = 1.25
SPLIT_RANGE = (2, 256)


def det_gradient(det, theta2, theta3, h: float = 1e-6):
    """Central finite differences ``(d det / d theta2, d det / d theta3)`` of a function ``det(theta2, theta3)``."""
    return ((det(theta2 + h, theta3) - det(theta2 - h, theta3)) / (2 * h),
            (det(theta2, theta3 + h) - det(theta2, theta3 - h)) / (2 * h))


def project_onto_singular(det, theta2, theta3, steps: int = 8, most: float = 0.05):
    """Newton steps along the gradient of ``det(theta2, theta3)`` onto ``det = 0`` (quadratic at simple zeros,
    halving at double zeros); each step is at most ``most`` radians.  Used for designs and robot chains alike."""
    for _ in range(steps):
        f = det(theta2, theta3)
        g2, g3 = det_gradient(det, theta2, theta3)
        n2 = g2 * g2 + g3 * g3
        step = np.divide(f, n2, out=np.zeros_like(f), where=n2 > 0)
        limit = most / np.sqrt(np.maximum(n2, TINY))
        step = np.clip(step, -limit, limit)
        theta2, theta3 = theta2 - step * g2, theta3 - step * g3
    return theta2, theta3


def det_theta2_coefficients(design: Design, theta3, xp=np):
    """``(A, B, C)`` with ``det J = -d4 (A cos theta2 + B sin theta2 + C)`` at the given theta3 (``xp``: the module
    of ``cos`` and ``sin``, numpy or, for one float, :mod:`math`)."""
    c3, s3 = xp.cos(theta3), xp.sin(theta3)
    u = design.d3 + design.d4 * c3
    lead = c3 * design.r2 - design.d3 * s3
    return lead * u, lead * design.r3, -design.d2 * s3 * u


def _length(a, b):
    """``hypot(a, b)`` for unit-scale values (several times faster than ``np.hypot``; the curves are traced on the
    normalised design, so nothing overflows)."""
    return np.sqrt(a * a + b * b)


def _sample(design: Design, theta3: np.ndarray):
    """The cosines and sines of theta2 of the two branches at each theta3 (``(n, 2)`` each, NaN where det J has no
    root in theta2) and their images ``rho, z`` (``(n, 2)``).

    ``theta2 = phase +- delta`` with ``cos(phase), sin(phase) = (A, B) / |(A, B)|`` and ``cos(delta) = -C / |(A, B)|``,
    so the cosines and sines of theta2 are algebraic: only theta3 needs trigonometric functions (numpy's cos and
    sin cost several times an arithmetic operation; theta2 is left to :attr:`SingularCurves.theta2`).  The second
    branch's image is the mirror ``(rho, -z)`` of the first's, set so (it equals the computed one to round-off): the
    pair checks and the labelling rely on it.
    """
    d2, d3, r2, r3, d4 = design.as_tuple()
    c3, s3 = np.cos(theta3), np.sin(theta3)
    u = d3 + d4 * c3
    lead = c3 * r2 - d3 * s3
    a, b, c = lead * u, lead * r3, -d2 * s3 * u
    amp = _length(a, b)
    good = amp > DEGENERATE * design.length_scale ** 2
    ratio = safe_divide(-c, amp, good, np.inf)
    ok = np.abs(ratio) <= 1.0
    cd = clip(ratio, -1.0, 1.0)
    sd = np.sqrt(np.maximum(1.0 - cd * cd, 0.0))
    safe = np.where(good, amp, 1.0)
    cp, sp = a / safe, b / safe
    c2 = np.stack([cp * cd - sp * sd, cp * cd + sp * sd], axis=1)  # cos(phase + delta), cos(phase - delta)
    s2 = np.stack([sp * cd + cp * sd, sp * cd - cp * sd], axis=1)
    c2[~ok], s2[~ok] = np.nan, np.nan
    # Column 0 (theta2 = phase + delta); column 1 is its mirror image: det J depends on theta2 only through
    # c2 u + r3 s2 = x - d2, which the two roots share, so they have the same rho and opposite z.
    x = d2 + c2[:, 0] * u + r3 * s2[:, 0]
    rho0 = np.where(ok, _length(x, r2 + d4 * s3), np.nan)
    z0 = np.where(ok, r3 * c2[:, 0] - s2[:, 0] * u, np.nan)
    return c2, s2, np.stack([rho0, rho0], axis=1), np.stack([z0, -z0], axis=1)


def _line_grid(n: int) -> np.ndarray:
    """``np.linspace(-pi, pi, n)`` with its second half the negated first, exactly (0 in the middle of an odd
    ``n``): the cosines and sines of a whole singular line are computed once per pair ``theta2, -theta2``."""
    grid = np.linspace(-np.pi, np.pi, n)
    half = n // 2
    grid[n - half:] = -grid[:half][::-1]
    if n % 2:
        grid[half] = 0.0
    return grid


def _line(design: Design, theta3: float, n: int):
    """``n`` samples of the whole singular line at ``theta3``: theta2 (:func:`_line_grid`) and the images
    ``rho, z`` (the forward kinematics, one cos and sin per pair ``theta2, -theta2``)."""
    d2, d3, r2, r3, d4 = design.as_tuple()
    theta2 = _line_grid(n)
    half = n // 2
    c2, s2 = np.cos(theta2[:n - half]), np.sin(theta2[:n - half])
    c2, s2 = np.concatenate([c2, c2[:half][::-1]]), np.concatenate([s2, -s2[:half][::-1]])
    c3, s3 = np.cos(theta3), np.sin(theta3)
    u = d3 + c3 * d4
    return theta2, _length(d2 + c2 * u + r3 * s2, r2 + s3 * d4), -s2 * u + r3 * c2


def _line_theta3(design: Design) -> list[float]:
    """theta3 values where det J = 0 for every theta2 (A = B = C = 0), sorted.  At most six candidates: scalar
    arithmetic (``math``: numpy's per-call cost is several times the work here); the rounding is ``np.round``'s
    (multiply, round half to even, divide)."""
    _d2, d3, r2, _r3, d4 = design.as_tuple()
    candidates = [0.0, math.pi]  # s3 = 0
    if r2 or d3:
        base = math.atan2(r2, d3)  # c3 r2 - d3 s3 = 0
        candidates += [base, base + math.pi]
    if d3 <= d4:
        base = math.acos(-d3 / d4)  # u = 0
        candidates += [base, -base]
    limit = LINE_TOL * design.length_scale ** 2
    lines = set()
    for t in candidates:
        t = (t + math.pi) % (2 * math.pi) - math.pi
        a, b, c = det_theta2_coefficients(design, t, math)
        if max(abs(a), abs(b), abs(c)) <= limit:
            lines.add(round(t * 1e14) / 1e14)
    return sorted(lines)


@lru_cache(maxsize=8)
def _initial_theta3(initial: int) -> np.ndarray:
    """The uniform theta3 samples before refinement (read-only, built once), offset so that no theta3 of a whole
    singular line (found analytically) is hit exactly."""
    t3 = np.linspace(-np.pi, np.pi, initial + 1) + (np.sqrt(5.0) - 1.0) / 2.0 * 2.0 * np.pi / initial
    t3.flags.writeable = False
    return t3


@dataclass(frozen=True, init=False)
class SingularCurves:
    """Points on the singular curves, in joint space and in the half-section.

    Attributes
    ----------
    theta2, theta3 : numpy.ndarray, shape (n,)
        Singular configurations (``|det J|`` at round-off); theta2, if not given, computed on first access, once.
    rho, z : numpy.ndarray, shape (n,)
        Their images in the half-section.
    branch : numpy.ndarray of int, shape (n,)
        Which traced curve each point belongs to; points of one branch are in tracing order and continuous (a branch
        ends where the curve has no point, e.g. at a turning point in theta3).
    spacing : float
        Largest gap between consecutive points of a branch in the section (except across a wrap), the accuracy of
        distances measured to this point set.
    line_branches : tuple of int
        Labels of the branches that are whole lines of singular configurations (theta3 fixed, every theta2).
    theta2_parts : tuple of numpy.ndarray or None
        ``(cos, sin, exact)``: theta2 is ``arctan2(sin, cos)`` (the traced branches), then ``exact`` (the lines).
    """

    theta3: np.ndarray
    rho: np.ndarray
    z: np.ndarray
    branch: np.ndarray
    spacing: float
    line_branches: tuple
    theta2_parts: tuple | None

    def __init__(self, theta2=None, *, theta3, rho, z, branch, spacing: float, line_branches: tuple = (),
                 theta2_parts: tuple | None = None):
        if theta2 is None and theta2_parts is None:
            raise InvalidParameter("theta2", None, "an array, or theta2_parts=(cos, sin, exact) to compute it from")
        given = {} if theta2 is None else {"theta2": theta2}  # the cached property's value, already computed
        self.__dict__.update(theta3=theta3, rho=rho, z=z, branch=branch, spacing=spacing, line_branches=line_branches,
                             theta2_parts=theta2_parts, **given)

    @cached_property
    def theta2(self) -> np.ndarray:
        """theta2 of every point (computed once from ``theta2_parts``)."""
        cos, sin, exact = self.theta2_parts
        return np.concatenate([np.arctan2(sin, cos), exact])

    @cached_property
    def points(self) -> np.ndarray:
        """``(n, 2)`` array of ``(rho, z)`` (built once: the searches and the polish use it several times)."""
        return np.column_stack([self.rho, self.z])

    @cached_property
    def obstacles(self) -> Obstacles:
        """The points as the obstacles of a square search (with the wall ``rho = 0``), built once per curves: the
        regular square's search and the RDW's polish share it."""
        return Obstacles(columns=(self.rho, self.z))

    def scaled(self, factor: float) -> SingularCurves:
        """The same curves with lengths multiplied by ``factor`` (angles unchanged)."""
        given = {"theta2": self.__dict__["theta2"]} if "theta2" in self.__dict__ else {}
        return SingularCurves(**given, theta3=self.theta3, rho=self.rho * factor, z=self.z * factor,
                              branch=self.branch, spacing=self.spacing * factor, line_branches=self.line_branches,
                              theta2_parts=self.theta2_parts)

    def polylines(self, gap: float | None = None) -> list[np.ndarray]:
        """The curves as ``(m, 2)`` polylines in the section, split wherever consecutive points are far apart."""
        gap = 3 * self.spacing if gap is None else gap
        lines = []
        for b in np.unique(self.branch):
            pts = self.points[self.branch == b]
            if len(pts) == 0:
                continue
            step = np.abs(np.diff(pts, axis=0))
            cut = np.flatnonzero(np.maximum(step[:, 0], step[:, 1]) > gap) + 1
            lines += [p for p in np.split(pts, cut) if len(p) > 1]
        return lines


def _refine(design: Design, t3: np.ndarray, spacing: float, max_levels: int):
    """Refine the theta3 samples until no interval fails :func:`_pair_checks`.

    An interval whose points are ``g`` apart is cut into about ``SPLIT_DENSITY g / spacing`` equal parts at once; one
    with a turning point is cut into :data:`TURNING_SPLIT` (the branches meet with a square-root behaviour, so
    locating it takes several levels).  Only the intervals that still fail
    are examined again, and the samples are sorted once at the end.  The compiled engine refines each interval depth
    first and in order (the same samples, sorted: an interval's split depends on its two end samples only).
    """
    if engine.compiled():
        from orthorobots.analysis import _singular_kernels

        return _singular_kernels.refine(design, t3, spacing, max_levels)
    found = [(t3, *_sample(design, t3))]
    nodes = found[0]  # a chain of samples; its pending intervals are the consecutive pairs
    pairs = np.arange(len(t3) - 1)  # index of each pending interval's left node
    for _ in range(max_levels):
        t3, rho, z = nodes[0], nodes[3], nodes[4]
        lo, hi = pairs, pairs + 1
        size, turning = _pair_checks(rho, z, lo, hi, spacing)
        split = ((size > spacing) | turning) & (t3[hi] - t3[lo] > MIN_INTERVAL)
        if not split.any():
            break
        lo, hi = lo[split], hi[split]
        counts = np.where(turning[split], TURNING_SPLIT,
                          np.clip(np.ceil(SPLIT_DENSITY * size[split] / spacing), *SPLIT_RANGE)).astype(int)
        # New chains [left end, counts - 1 new samples, right end], one per split interval.
        length = counts + 1
        start = np.r_[0, np.cumsum(length)[:-1]]
        owner = np.repeat(np.arange(len(counts)), length)
        j = np.arange(length.sum()) - start[owner]  # position in the chain
        inner = (j > 0) & (j < counts[owner])
        frac = j / counts[owner]
        chain_t3 = t3[lo][owner] + (t3[hi] - t3[lo])[owner] * frac
        chain_t3[j == 0] = t3[lo]
        chain_t3[j == counts[owner]] = t3[hi]
        mid = chain_t3[inner]
        found.append((mid, *_sample(design, mid)))
        chain = []
        for values, new in zip(nodes, found[-1], strict=True):
            out = np.empty((len(owner), *values.shape[1:]))
            out[j == 0] = values[lo]
            out[j == counts[owner]] = values[hi]
            out[inner] = new
            chain.append(out)
        nodes = tuple(chain)
        pairs = np.flatnonzero(j < counts[owner])
    t3, c2, s2, rho, z = (np.concatenate(v) for v in zip(*found, strict=True))
    order = np.argsort(t3, kind="stable")
    return t3[order], c2[order], s2[order], rho[order], z[order]


def _pair_checks(rho, z, lo, hi, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """For the intervals between samples ``lo`` and ``hi`` (rows): the largest gap of a branch (the smaller of the
    direct and the crossed pairing: the branches may swap labels), and whether a turning point (where the two
    branches meet) lies inside and is not yet located within ``spacing / 2``."""
    has_lo, has_hi = np.isfinite(rho[lo, 0]), np.isfinite(rho[hi, 0])  # a sample has both roots or neither
    # The columns are mirror images (see _sample): both branches' gaps, and both crossed pairings', are the same.
    drho, z_lo, z_hi = rho[hi, 0] - rho[lo, 0], z[lo, 0], z[hi, 0]
    gap = _length(drho, z_hi - z_lo)
    cross = _length(drho, z_hi + z_lo)  # (rho, z) of hi's column 1 is (rho, -z) of its column 0
    size = np.where(has_lo & has_hi, np.minimum(gap, cross), 0.0)
    across = np.where(np.isfinite(rho[:, 0]), 2 * np.abs(z[:, 0]), 0.0)  # the distance between the two branches
    turning = (has_lo ^ has_hi) & (np.maximum(across[lo], across[hi]) > spacing / 2)
    return size, turning


def _branches(t3, c2, s2, rho, z):
    """Split the sorted samples into continuous branches: lists of the cosines and sines of theta2, theta3, labels
    and images, and the number of branches."""
    # Relabel the branches by continuity: swap the columns after every sample where crossing over is closer.
    # (Both columns' distances are the same, the columns being mirror images: see _sample.)
    drho = np.diff(rho[:, 0])
    direct = np.nan_to_num(_length(drho, np.diff(z[:, 0])))
    crossed = np.nan_to_num(_length(drho, z[1:, 0] + z[:-1, 0]))
    parity = np.concatenate([[0], np.cumsum(crossed < direct) % 2]).astype(bool)
    c2[parity], s2[parity], rho[parity], z[parity] = (v[parity, ::-1] for v in (c2, s2, rho, z))
    # Each continuous run of a column (no missing root between consecutive samples) is one branch.
    cos, sin, theta3, branch, images = [], [], [], [], []
    label = 0
    for column in (0, 1):
        finite = np.isfinite(rho[:, column])
        starts = np.flatnonzero(finite & ~np.concatenate([[False], finite[:-1]]))
        ends = np.flatnonzero(finite & ~np.concatenate([finite[1:], [False]])) + 1
        for a, b in zip(starts, ends, strict=True):
            cos.append(c2[a:b, column])
            sin.append(s2[a:b, column])
            theta3.append(t3[a:b])
            images.append((rho[a:b, column], z[a:b, column]))
            branch.append(np.full(b - a, label))
            label += 1
    return cos, sin, theta3, branch, images, label


def _join(values: list) -> np.ndarray:
    """The arrays end to end (the one array itself if there is one)."""
    return np.concatenate(values) if len(values) > 1 else values[0] if values else np.empty(0)


def _no_curves() -> SingularCurves:
    empty = np.empty(0)
    return SingularCurves(theta2=empty, theta3=empty, rho=empty, z=empty, branch=np.empty(0, int), spacing=0.0)


def singular_curves(design: Design, spacing: float, initial: int = 1024, max_levels: int = 40) -> SingularCurves:
    """Trace the singular curves of ``design`` with points at most ``spacing`` apart in the half-section.

    Parameters
    ----------
    design : Design
    spacing : float
        Target largest gap between consecutive points (length units).
    initial : int
        Number of uniform theta3 samples before refinement.
    max_levels : int
        Refinement levels (each may halve every interval that is still too coarse).

    Returns
    -------
    SingularCurves
    """
    scale = design.length_scale
    if abs(scale - 1.0) > UNIT_SCALE_TOL:  # trace the normalised design (any size traces the same curves), scale back
        unit = Design(**{k: v / scale for k, v in design.as_dict().items()})
        return singular_curves(unit, spacing / scale, initial, max_levels).scaled(scale)
    t3, c2, s2, rho, z = _refine(design, _initial_theta3(initial), spacing, max_levels)
    # Whole lines of singular configurations, sampled in theta2 fine enough for the spacing (|dP/dtheta2| along one).
    line_t3 = _line_theta3(design)
    sizes = [math.ceil(2 * math.pi * math.hypot(design.d3 + design.d4 * math.cos(t), design.r3) / spacing) + 2
             for t in line_t3]
    if engine.compiled():  # the branches, the lines and the spacing in one pass, into arrays of their final size
        from orthorobots.analysis import _singular_kernels

        parts, theta3, rho, z, branch, label, achieved = _singular_kernels.curves(t3, c2, s2, rho, z, design,
                                                                                 line_t3, sizes, 4 * spacing)
        if not len(theta3):
            return _no_curves()
        return SingularCurves(theta2_parts=parts, theta3=theta3, rho=rho, z=z, branch=branch,
                              spacing=max(achieved, 0.0), line_branches=tuple(range(label - len(sizes), label)))
    cos, sin, theta3, branch, images, label = _branches(t3, c2, s2, rho, z)
    exact, lines = [], []
    for t, n_line in zip(line_t3, sizes, strict=True):
        line, line_rho, line_z = _line(design, t, n_line)
        theta3.append(np.full(n_line, t))
        exact.append(wrap_angle(line))
        images.append((line_rho, line_z))
        branch.append(np.full(n_line, label))
        lines.append(label)
        label += 1
    if not theta3:
        return _no_curves()
    theta3, branch = _join(theta3), _join(branch)
    rho, z = (_join(v) for v in zip(*images, strict=True))
    steps = _length(np.diff(rho), np.diff(z))[np.diff(branch) == 0]
    achieved = float(np.max(steps[steps <= 4 * spacing], initial=0.0))
    return SingularCurves(theta2_parts=(_join(cos), _join(sin), _join(exact)), theta3=theta3, rho=rho,
                          z=z, branch=branch, spacing=max(achieved, 0.0), line_branches=tuple(lines))

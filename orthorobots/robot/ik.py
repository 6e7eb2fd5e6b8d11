"""All inverse-kinematic solutions of a 3R orthogonal manipulator, in closed form and vectorised.

For a point of the half-section ``(rho, z)`` write ``u = d3 + d4 c3``, ``y = r2 + d4 s3`` and
``X = c2 u + r3 s2`` (so that ``x = d2 + X``).  Then ``X^2 + z^2 = u^2 + r3^2`` and
``2 d2 X = R(theta3) = rho^2 + z^2 - d2^2 - r2^2 - r3^2 - d3^2 - d4^2 - 2 d4 (d3 c3 + r2 s3)``.

- ``d2 != 0``: eliminating X gives ``R^2 = 4 d2^2 (u^2 + r3^2 - z^2)``, a degree-2 trigonometric polynomial in
  theta3 (the classical quartic); each real root gives one X and one theta2: up to four solutions.
- ``d2 = 0``: ``R(theta3) = 0`` is of degree 1 (two roots) and ``X = +-sqrt(u^2 + r3^2 - z^2)``: up to four.

theta2 follows from ``(X, z) = Rot(-theta2) (u, r3)``.  Every solution is checked by forward kinematics and dropped
if it misses the point by more than ``1e-9`` times the design's length scale.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np

from orthorobots import engine
from orthorobots._tolerances import TINY
from orthorobots.robot import trigpoly
from orthorobots.robot._checks import as_design, as_rows
from orthorobots.robot._rows import row_count, row_nanmax, row_nanmin, unit_steps, valid_first
from orthorobots.robot.design import Design
from orthorobots.robot.kinematics import planar_position
from orthorobots.robot.trigpoly import SMALL, trig_roots

__all__ = ["inverse_kinematics", "section_best", "section_conditioning", "section_grid", "section_ik",
           "square_least_best", "theta3_polynomial"]

#: Tolerance of the forward-kinematics check, relative to the design's length scale.
FK_TOL = 1e-9
#: How negative ``u^2 + r3^2 - z^2`` (``d2 = 0``) may be, relative to the squared length scale, and still count as
#: zero (a tangent point: X = 0).
RADICAND_TOL = 1e-12
#: Below this ``u^2 + r3^2`` (relative to the squared length scale) theta2 is undefined: the point is on the axis of
#: the second joint's circle.
NORM_TOL = 1e-24
#: Beyond the reach by this fraction (and by a thousand times :data:`FK_TOL`) no point has an IK solution: the
#: compiled :func:`section_best` skips those points.
BEYOND_REACH = 1e-6


#: The tolerances of :mod:`orthorobots.robot.trigpoly` and of this module that the compiled kernels use, and
#: :data:`~orthorobots.robot.trigpoly.TRISECT_GUESS` (``trisect``).
KernelTolerances = NamedTuple("KernelTolerances", [(name, float) for name in (
    "zero", "circle2", "check", "residual", "tiny", "newton", "fk", "radicand", "norm")] + [("trisect", tuple)])
#: The reference's tolerances (``circle2`` is :data:`~orthorobots.robot.trigpoly.CIRCLE_TOL` squared, as there).
KERNEL_TOLERANCES = KernelTolerances(
    zero=trigpoly.ZERO, circle2=trigpoly.CIRCLE_TOL ** 2, check=trigpoly.CHECK_TOL, residual=trigpoly.RESIDUAL_TOL,
    tiny=TINY, newton=trigpoly.NEWTON_STEP, fk=FK_TOL, radicand=RADICAND_TOL, norm=NORM_TOL,
    trisect=trigpoly.TRISECT_GUESS)
#: The probes of the quartic's substitution and cos, sin of each probe's phase ``phi = probe - pi`` and of ``2 phi``,
#: as numpy computes them (the kernels' phases are then the reference's).
_PROBES = trigpoly._PROBES
_PROBE_COS, _PROBE_SIN = np.cos(_PROBES), np.sin(_PROBES)
_PHASES = np.column_stack([np.cos(_PROBES - np.pi), np.sin(_PROBES - np.pi), np.cos(2 * (_PROBES - np.pi)),
                           np.sin(2 * (_PROBES - np.pi))])
_NO_MIRROR, _NO_ROOTS = np.empty(0, dtype=np.int64), np.empty((0, 4))


def kernel_arguments(design: Design, rho, z) -> tuple:
    """The first arguments of the compiled kernels (:mod:`orthorobots.robot._ik_kernels`): the unit design, its
    length scale, the points, the probes and :data:`KERNEL_TOLERANCES`."""
    return (*design.as_tuple(), float(design.length_scale), np.ascontiguousarray(rho, dtype=float),
            np.ascontiguousarray(z, dtype=float), _PROBES, _PROBE_COS, _PROBE_SIN, _PHASES, KERNEL_TOLERANCES)


def _kernel_conditioning(design: Design, rho, z, roots=None):
    """The kernel of :func:`section_conditioning` on a unit design: ``theta2, theta3, kinv`` (n, 4), ``count``,
    ``bad`` (rows the reference must solve) and ``general`` (rows whose polynomial is a quartic); ``roots`` (n, 4):
    the theta3 of every point, found by the reference (then only the rest is computed by the kernel)."""
    from orthorobots.robot import _ik_kernels

    return _ik_kernels.section_conditioning(*kernel_arguments(design, rho, z), _NO_ROOTS if roots is None else roots)


def _kernel_best(design: Design, rho, z, mirror=None):
    """The kernel of :func:`section_best` on a unit design: ``best, worst, count, bad, general``; points beyond the
    reach (:func:`_beyond`) are not solved, and ``mirror`` pairs ``(rho, z)`` with ``(rho, -z)`` (one solve)."""
    from orthorobots.robot import _ik_kernels

    return _ik_kernels.section_best(*kernel_arguments(design, rho, z), _beyond(design),
                                    _NO_MIRROR if mirror is None else mirror)


def theta3_polynomial(design: Design, rho, z) -> np.ndarray:
    """Coefficient rows ``(a0, a1, b1, a2, b2)`` of the trigonometric polynomial in theta3 whose real roots are the
    theta3 of the IK solutions of each ``(rho, z)`` (see the module notes): ``(n, 5)``.

    For ``d2 != 0`` it is the classical quartic; for ``d2 = 0`` it is of degree 1.
    """
    rho = np.atleast_1d(np.asarray(rho, dtype=float))
    z = np.atleast_1d(np.asarray(z, dtype=float))
    d2, d3, r2, r3, d4 = design.as_tuple()
    k0 = rho * rho + z * z - d2 * d2 - r3 * r3 - d3 * d3 - d4 * d4 - r2 * r2
    one = np.ones_like(k0)
    if d2 == 0.0:
        coeffs = np.stack([k0, -2 * d4 * d3 * one, -2 * d4 * r2 * one, 0 * one, 0 * one], axis=1)
    else:
        coeffs = np.stack([
            k0 * k0 + 2 * d4 * d4 * (d3 * d3 + r2 * r2) - 4 * d2 * d2 * (d3 * d3 + d4 * d4 / 2 + r3 * r3 - z * z),
            -4 * k0 * d4 * d3 - 8 * d2 * d2 * d3 * d4,
            -4 * k0 * d4 * r2,
            (2 * d4 * d4 * (d3 * d3 - r2 * r2) - 2 * d2 * d2 * d4 * d4) * one,
            4 * d4 * d4 * d3 * r2 * one,
        ], axis=1)
    return coeffs


def _theta3_roots(design: Design, rho: np.ndarray, z: np.ndarray) -> np.ndarray:
    roots, _ = trig_roots(theta3_polynomial(design, rho, z))
    return roots


def _theta3_roots_cos_sin(design: Design, rho: np.ndarray, z: np.ndarray):
    """The theta3 roots of every point and their cos and sin (those of the quartic's closed form carried from it,
    :func:`orthorobots.robot.trigpoly._roots_cos_sin`)."""
    roots, _, c3, s3 = trigpoly._roots_cos_sin(theta3_polynomial(design, rho, z))
    return roots, c3, s3


def _unit(design: Design, rho, z):
    """The design and the points divided by the design's length scale (see :func:`section_ik`)."""
    rho = np.atleast_1d(np.asarray(rho, dtype=float))
    z = np.atleast_1d(np.asarray(z, dtype=float))
    rho, z = np.broadcast_arrays(rho, z)
    scale = design.length_scale
    if scale != 1.0:
        design = _unit_design(design)
        rho, z = rho / scale, z / scale
    return design, rho, z


@functools.lru_cache(maxsize=1024)
def _unit_design(design: Design) -> Design:
    scale = design.length_scale
    return Design(**{k: v / scale for k, v in design.as_dict().items()})


def _solve(design: Design, rho: np.ndarray, z: np.ndarray) -> dict:
    """Every candidate solution of each point (four slots, unsorted) with the quantities the Jacobian reuses:
    ``t2, t3, valid`` and ``c2, s2, c3, s3, x, y, u`` (tip at theta1 = 0: ``x, y``; ``u = d3 + d4 c3``)."""
    d2, d3, r2, r3, d4 = design.as_tuple()
    t3, c3, s3 = _theta3_roots_cos_sin(design, rho, z)
    zz = z[:, None]
    if d2 == 0.0:  # two roots in theta3 (degree 1), each with two X of opposite signs
        t3, c3, s3 = t3[:, :2], c3[:, :2], s3[:, :2]
        u = d3 + d4 * c3
        radicand = u * u + r3 * r3 - zz * zz
        root = np.sqrt(np.maximum(radicand, 0.0))
        root = np.where(radicand >= -RADICAND_TOL * design.length_scale ** 2, root, np.nan)
        # Slots [+X of root 0, +X of root 1, -X of root 0, -X of root 1], built as (n, 2, 2) (a reshape, no copy).
        n = len(rho)
        big_x = np.stack([root, -root], axis=1).reshape(n, 4)
        t3, c3, s3, u = (np.broadcast_to(v[:, None, :], (n, 2, 2)).reshape(n, 4) for v in (t3, c3, s3, u))
    else:
        u = d3 + d4 * c3
        k0 = (rho * rho + z * z - d2 * d2 - r3 * r3 - d3 * d3 - d4 * d4 - r2 * r2)[:, None]
        big_x = (k0 - 2 * d4 * (d3 * c3 + r2 * s3)) / (2 * d2)
    norm = u * u + r3 * r3
    good_norm = norm > NORM_TOL * design.length_scale ** 2
    safe = np.where(good_norm, norm, 1.0)
    c2 = (u * big_x + r3 * zz) / safe
    s2 = (r3 * big_x - u * zz) / safe
    t2 = np.where(good_norm, np.arctan2(s2, c2), np.nan)
    # Forward kinematics of the solution (cos and sin of its theta2 are c2, s2 normalised).
    length = np.sqrt(c2 * c2 + s2 * s2)  # unit lengths: no overflow (np.hypot is several times slower)
    length = np.where(length > 0, length, 1.0)  # c2 = s2 = 0 where u = r3 = 0: theta2 is NaN there
    c2, s2 = c2 / length, s2 / length
    x = d2 + c2 * u + r3 * s2
    y = r2 + d4 * s3
    zc = r3 * c2 - s2 * u
    dr, dz = np.sqrt(x * x + y * y) - rho[:, None], zc - zz
    miss = np.sqrt(dr * dr + dz * dz)
    valid = np.isfinite(t2) & np.isfinite(t3) & (miss <= FK_TOL * max(design.length_scale, 1.0))
    return {"t2": t2, "t3": t3, "valid": valid, "c2": c2, "s2": s2, "c3": c3, "s3": s3, "x": x, "y": y, "u": u}


def section_ik(design: Design, rho, z):
    """All ``(theta2, theta3)`` that put the tip at distance ``rho`` from the first axis and height ``z``.

    Parameters
    ----------
    design : Design
    rho, z : array_like, shape (n,)
        Points of the half-section (rho >= 0).

    Returns
    -------
    theta2, theta3 : numpy.ndarray, shape (n, 4)
        Solutions, NaN-padded; valid ones first in each row.
    count : numpy.ndarray of int, shape (n,)
        Number of solutions of each point (0, 2 or 4 away from singular curves).

    Notes
    -----
    Lengths are divided by the design's length scale first (the angles do not depend on it), so that designs of any
    size give the same solutions: the quartic's coefficients grow with the fourth power of the lengths.
    """
    design, rho, z = _unit(design, rho, z)
    if engine.compiled() and len(rho):
        t2, t3, _, count = _compiled_conditioning(design, rho, z)
        return t2, t3, count
    sol = _solve(design, rho, z)
    t2, t3 = valid_first(sol["valid"], sol["t2"], sol["t3"])
    return t2, t3, row_count(sol["valid"])


def _compiled_conditioning(design: Design, rho: np.ndarray, z: np.ndarray):
    """The compiled kernel of :func:`section_conditioning` on a unit design.  Rows it cannot certify (its
    closed-form checks fail) are solved again by the reference; a call the reference solves by the companion matrix
    (see :func:`_companion_route`) gets the reference's roots, and the rest from the kernel."""
    t2, t3, kinv, count, bad, general = _kernel_conditioning(design, rho, z)
    if _companion_route(general):
        return _kernel_conditioning(design, rho, z, _theta3_roots(design, rho, z))[:4]
    if bad.any():
        t2[bad], t3[bad], kinv[bad], count[bad] = _reference_conditioning(design, rho[bad], z[bad])
    return t2, t3, kinv, count


def _companion_route(general: np.ndarray) -> bool:
    """True when the reference solves a call whose quartic rows are ``general`` by the companion matrix (fewer than
    :data:`~orthorobots.robot.trigpoly.SMALL` of them, see :func:`~orthorobots.robot.trigpoly.trig_roots`) rather
    than by the closed form the kernels evaluate: the compiled engine then takes the reference's roots, so that both
    engines give the same numbers."""
    return 0 < np.count_nonzero(general) < SMALL


def section_conditioning(design: Design, rho, z):
    """:func:`section_ik` and the conditioning index ``k^-1`` of every solution, in one pass (closed form).

    The Gram matrix ``J^T J`` of the positional Jacobian has closed-form entries in the quantities the IK computes
    (``x^2 + y^2``, ``u^2 + r3^2``, ``d4^2``, ``-y z``, ``d4 (y c2 s3 + x c3)``, ``-d4 r3 s3``), so no Jacobian is
    built; :func:`orthorobots.robot.conditioning.gram_inverse_condition` gives ``k^-1`` from them and ``det J``.

    Returns
    -------
    theta2, theta3, kinv : numpy.ndarray, shape (n, 4)
        NaN-padded, valid solutions first.
    count : numpy.ndarray of int, shape (n,)
    """
    design, rho, z = _unit(design, rho, z)
    if engine.compiled() and len(rho):
        return _compiled_conditioning(design, rho, z)
    return _reference_conditioning(design, rho, z)


def _reference_conditioning(design: Design, rho: np.ndarray, z: np.ndarray):
    """:func:`section_conditioning` of a unit design by array operations (the numpy engine)."""
    from orthorobots.robot.conditioning import gram_inverse_condition

    d2, d3, r2, r3, d4 = design.as_tuple()
    sol = _solve(design, rho, z)
    c2, c3, s3, x, y, u = (sol[k] for k in ("c2", "c3", "s3", "x", "y", "u"))
    zz = z[:, None]
    det = -d4 * ((c3 * r2 - d3 * s3) * (x - d2) - d2 * s3 * u)
    kinv = gram_inverse_condition(x * x + y * y, u * u + r3 * r3, np.full_like(x, d4 * d4), -y * zz,
                                  d4 * (y * c2 * s3 + x * c3), -d4 * r3 * s3, det)
    t2, t3, kinv = valid_first(sol["valid"], sol["t2"], sol["t3"], kinv)
    return t2, t3, kinv, row_count(sol["valid"])


def section_best(design: Design, rho, z):
    """The largest and smallest ``k^-1`` over each point's IK solutions (0 where there is none) and their number:
    the reductions of :func:`section_conditioning` without the joint angles (the compiled engine skips them).

    Returns
    -------
    best, worst : numpy.ndarray, shape (n,)
    count : numpy.ndarray of int, shape (n,)
    """
    design, rho, z = _unit(design, rho, z)
    if engine.compiled() and len(rho):
        best, worst, count, bad, general = _kernel_best(design, rho, z)
        if _companion_route(general):
            return _extremes(*_kernel_conditioning(design, rho, z, _theta3_roots(design, rho, z))[2:4])
        _resolve_bad(design, rho, z, bad, best, worst, count)
        return best, worst, count
    return _extremes(*_reference_conditioning(design, rho, z)[2:])


def square_least_best(design: Design, center, half: float, perimeter: int, samples: int) -> float | None:
    """``min(section_best(design, rho, z)[0])`` over the points ``(rho, z)`` of the square of centre ``center`` and
    half-edge ``half``, its ``perimeter(perimeter)`` then its ``samples(samples)``
    (:class:`~orthorobots.analysis.squares.Square`), in one compiled pass; None when the numpy engine runs or when
    :func:`section_best` would take another route for them (the companion matrix, or rows the kernel cannot
    certify): the caller then evaluates the points itself.  The same number as that minimum."""
    if not engine.compiled():
        return None
    from orthorobots.robot import _square_kernels

    scale = design.length_scale
    unit = _unit_design(design) if scale != 1.0 else design  # as _unit does for the points
    d2, d3, r2, r3, d4, unit_scale, _, _, *constants = kernel_arguments(unit, (), ())
    least, general, bad = _square_kernels.square_least_best(d2, d3, r2, r3, d4, unit_scale, float(scale),
                                                            float(center[0]), float(center[1]), float(half),
                                                            unit_steps(perimeter), int(samples), *constants,
                                                            _beyond(unit))
    if bad or 0 < general < SMALL:  # rows the reference solves, or a call it solves by the companion matrix
        return None
    return least


def section_grid(design: Design, rho, z, chunk: int):
    """:func:`section_best` at the nodes of the grid ``np.meshgrid(rho, z)``, as ``(nz, nr)`` arrays, by the
    compiled kernel (which solves the polynomial of ``(rho, z)`` and ``(rho, -z)`` once on a grid symmetric about
    ``z = 0``); None when the numpy engine runs (the caller then solves the points itself).

    The numbers are those of :func:`section_best` called on the grid's points in row-major runs of ``chunk``: a run
    with fewer than :data:`~orthorobots.robot.trigpoly.SMALL` quartic rows is solved by the reference's route.
    """
    if not engine.compiled():
        return None
    rho = np.asarray(rho, dtype=float)
    z = np.asarray(z, dtype=float)
    scale = design.length_scale
    if scale != 1.0:  # as _unit does for the points
        design, rho, z = _unit_design(design), rho / scale, z / scale
    nz, nr = len(z), len(rho)
    rr, zz = np.tile(rho, nz), np.repeat(z, nr)  # the points of np.meshgrid(rho, z), row by row
    mirror = np.full((nz, nr), -1, dtype=np.int64)
    if np.array_equal(z[::-1], -z):  # row k's mirror image is row nz - 1 - k
        half = nz // 2
        mirror[:half] = np.arange((nz - 1) * nr, (nz - half - 1) * nr, -nr)[:, None] + np.arange(nr)
        mirror[nz - half:] = -2
    best, worst, count, bad, general = _kernel_best(design, rr, zz, mirror.ravel())
    for start in range(0, max(len(rr), 1), chunk):
        if _companion_route(general[start:start + chunk]):
            bad[start:start + chunk] = True  # (rare) solved by the reference
    _resolve_bad(design, rr, zz, bad, best, worst, count)
    return best.reshape(nz, nr), worst.reshape(nz, nr), count.reshape(nz, nr)


def _beyond(design: Design) -> float:
    """The squared distance beyond which the compiled kernels skip a point of a unit design: beyond the reach by a
    millionth (a thousand times the forward-kinematics tolerance), where no point has a solution."""
    from orthorobots.robot.kinematics import reach

    return (reach(design)[0] * (1.0 + BEYOND_REACH) + 1e3 * FK_TOL) ** 2


def _extremes(kinv: np.ndarray, count: np.ndarray):
    """The reductions of :func:`section_best` from the ``k^-1`` of each point's solutions."""
    return np.where(count > 0, row_nanmax(kinv), 0.0), np.where(count > 0, row_nanmin(kinv), 0.0), count


def _resolve_bad(design: Design, rho, z, bad, best, worst, count) -> None:
    """Replace the kernel's answer on the ``bad`` points by the reference's (in place)."""
    if bad.any():
        best[bad], worst[bad], count[bad] = _extremes(*_reference_conditioning(design, rho[bad], z[bad])[2:])


def inverse_kinematics(design: Design, points):
    """All joint configurations reaching each 3D point.

    Parameters
    ----------
    design : Design
    points : array_like, shape (n, 3) or (3,)
        Points ``(x, y, z)``, one per row (or a single point).

    Returns
    -------
    q : numpy.ndarray, shape (n, 4, 3)
        ``(theta1, theta2, theta3)`` of each solution, angles in ``[-pi, pi]``, NaN-padded.
    count : numpy.ndarray of int, shape (n,)

    Raises
    ------
    InvalidParameter
        If ``design`` is not a :class:`Design` or ``points`` has another shape.

    Examples
    --------
    >>> from orthorobots.robot.design import Design
    >>> q, n = inverse_kinematics(Design(r2=1, d4=1.5), [[1.5, 0.0, 0.0]])
    >>> int(n[0])
    4
    """
    design = as_design(design)
    points = as_rows(points, "points", 3, "point (x, y, z)", single=True)
    rho = np.hypot(points[:, 0], points[:, 1])
    t2, t3, count = section_ik(design, rho, points[:, 2])
    x, y, _ = planar_position(design, t2, t3)
    t1 = np.arctan2(points[:, 1, None], points[:, 0, None]) - np.arctan2(y, x)
    t1 = np.mod(t1 + np.pi, 2 * np.pi) - np.pi
    return np.stack([t1, t2, t3], axis=-1), count

"""What limits each square: where the regular square and the RDW touch the obstacles their searches avoid.

The searches of :mod:`orthorobots.analysis.rdw` grow a square until it meets an obstacle: the singular curves (the
workspace boundary is made of them), the first axis ``rho = 0`` and, for the RDW, the level curve ``k^-1 = kmin`` of
its rule's field (the paper's rule: the largest ``k^-1`` over a point's IK solutions; the fixed posture: the ``k^-1``
of one IK branch). The paper's Steps 4-5 also keep the RDW inside the regular square. :func:`square_limits` measures
the gap between a square's edges and each of these obstacle sets, and returns the points where the gap is within the
analysis' stated tolerance (:attr:`~orthorobots.analysis.pipeline.Analysis.tolerance`): there the square touches
what limits it.

Kinds of contact:

``"boundary"``
    a singular curve that bounds the workspace (just beyond the contact, no point is reachable);
``"singular"``
    a singular curve inside the workspace (beyond it, the point still has IK solutions);
``"kmin"``
    the level curve ``k^-1 = kmin`` of the square's rule (RDW only), located by bisection of exact evaluations
    along rays of the square;
``"axis"``
    the first axis ``rho = 0``;
``"regular"``
    the regular square's edge (the paper's method only).

Gaps are Chebyshev distances from the square's centre minus its half-edge: positive when the obstacle lies outside
the square, negative when the square crosses it (the paper's Steps 4-5 test scan points only and may cross the level
curve by up to a scan step).
"""

from __future__ import annotations

import numpy as np

from orthorobots.analysis.section import point_conditioning, point_extremes

__all__ = ["KINDS", "SIDES", "branch_kinv", "branch_singular", "rule_kinv", "square_limits"]

#: The kinds of limit, in the order a legend names them.
KINDS = ("boundary", "singular", "kmin", "axis", "regular")
#: The sides of a square, with their outward normals and their tangents.
SIDES = {"left": ((-1.0, 0.0), (0.0, 1.0)), "right": ((1.0, 0.0), (0.0, 1.0)),
         "bottom": ((0.0, -1.0), (1.0, 0.0)), "top": ((0.0, 1.0), (1.0, 0.0))}
#: Rays per side along which the level curve is bisected (a DH design; a robot chain's numeric IK is slower, so it
#: gets :data:`CHAIN_RAYS`), and coarse samples along each ray before the bisection.
RAYS = 129
CHAIN_RAYS = 33
RAY_SAMPLES = 17


def _fast_workspace(analysis):
    """The analysis' workspace, with the closed-form Jacobians for a DH design (identical to 1e-10, faster)."""
    if analysis.design is not None:
        from orthorobots.analysis.workspace import DHWorkspace

        return DHWorkspace(analysis.design, "closed-form")
    return analysis.workspace


def branch_kinv(analysis):
    """``kinv(rho, z)``: the ``k^-1`` of each point's IK solution in the fixed-posture RDW's branch (0 where the
    branch has none), in the analysis' length units; None when the fixed-posture RDW was not computed.

    The branch is the aspect ``analysis.branch["aspect"]`` of the joint grid the pipeline used
    (:func:`~orthorobots.analysis.posture.aspect_table`), so this is the field that RDW was searched on.
    """
    if not analysis.branch or "aspect" not in analysis.branch:
        return None
    from orthorobots.analysis.posture import aspect_table, solution_aspects

    workspace = _fast_workspace(analysis)
    unit = workspace.normalized()
    scale = float(workspace.length_scale)
    table = analysis.aspects if analysis.aspects is not None else aspect_table(unit, analysis.section)
    aspect = int(analysis.branch["aspect"])

    def kinv(rho, z) -> np.ndarray:
        cond = point_conditioning(unit, np.ravel(rho) / scale, np.ravel(z) / scale)
        owner = solution_aspects(unit, table, cond)
        return np.where((owner == aspect) & np.isfinite(cond.kinv), cond.kinv, 0.0).max(axis=1)

    return kinv


def branch_singular(analysis) -> np.ndarray | None:
    """Which singular points belong to the fixed-posture RDW's branch: ``(n,)`` booleans over
    ``analysis.singular.points``, True where a configuration of the branch is singular there (the branch's aspect
    lies on one side of the singular configuration, or on both); None when the fixed-posture RDW was not computed.

    The sides are probed one and a half and three joint-grid steps away (the farther probes for crossings of
    singular curves), along the gradient of ``det J`` and along both joint axes (the gradient vanishes on a double
    zero, e.g. ``cos^2 theta3`` of type C).
    """
    if not analysis.branch or "aspect" not in analysis.branch:
        return None
    from orthorobots.analysis.posture import aspect_table
    from orthorobots.analysis.singular import det_gradient

    unit = _fast_workspace(analysis).normalized()
    table = analysis.aspects if analysis.aspects is not None else aspect_table(unit, analysis.section)
    sing = analysis.singular
    t2, t3 = np.asarray(sing.theta2, dtype=float), np.asarray(sing.theta3, dtype=float)
    g2, g3 = det_gradient(unit.det, t2, t3)
    norm = np.hypot(g2, g3)
    norm = np.where(norm > 0, norm, np.inf)
    step = table.theta2[1] - table.theta2[0]
    mine = np.zeros(len(t2), dtype=bool)
    one, zero = np.ones_like(t2), np.zeros_like(t2)
    for u2, u3 in ((g2 / norm, g3 / norm), (one, zero), (zero, one)):
        for sign in (1.5, -1.5, 3.0, -3.0):
            p2, p3 = t2 + sign * step * u2, t3 + sign * step * u3
            mine |= table.lookup(p2, p3, np.sign(unit.det(p2, p3)).astype(int)) == int(analysis.branch["aspect"])
    return mine


def rule_kinv(analysis, rule: str):
    """``kinv(rho, z)`` of the RDW rule ``rule``: the largest ``k^-1`` over the IK solutions (``"any"``) or the
    branch's (``"fixed"``, see :func:`branch_kinv`)."""
    if rule == "fixed":
        return branch_kinv(analysis)
    workspace = _fast_workspace(analysis)

    def kinv(rho, z) -> np.ndarray:
        return point_extremes(workspace, np.ravel(rho), np.ravel(z))[0]

    return kinv


def _side(center: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Index into :data:`SIDES` of the side of the square around ``center`` that faces each point."""
    d = points - center
    horizontal = np.abs(d[:, 0]) >= np.abs(d[:, 1])
    return np.where(horizontal, np.where(d[:, 0] < 0, 0, 1), np.where(d[:, 1] < 0, 2, 3))


def _contacts(kind: str, center, points: np.ndarray, gaps: np.ndarray, tol: float, split: float) -> list[dict]:
    """One contact per run of touching points (gap within ``tol``) along each side: the point of least gap; runs
    closer than ``split`` (e.g. at a corner, on two sides) count once."""
    names = list(SIDES)
    touching = gaps <= tol
    if not touching.any():
        return []
    pts, gap = points[touching], gaps[touching]
    side = _side(np.asarray(center, dtype=float), pts)
    out = []
    for k in np.unique(side):
        on = np.flatnonzero(side == k)
        along = pts[on, 1] if k < 2 else pts[on, 0]
        order = on[np.argsort(along)]
        runs = np.split(order, np.flatnonzero(np.diff(np.sort(along)) > split) + 1)
        for run in runs:
            i = run[np.argmin(gap[run])]
            out.append({"kind": kind, "side": names[k], "point": [float(pts[i, 0]), float(pts[i, 1])],
                        "gap": float(gap[i])})
    kept: list[dict] = []  # a contact at a corner is found on both its sides: keep the one of least gap
    for c in sorted(out, key=lambda c: c["gap"]):
        if all(np.abs(np.subtract(c["point"], o["point"])).max() > split for o in kept):
            kept.append(c)
    return kept


def _singular(analysis, square, workspace, tol: float) -> tuple[float, list[dict]]:
    """Gap to the singular points and the contacts with them, each told ``"boundary"`` or ``"singular"`` by the
    number of IK solutions just beyond it (along the outward normal of its side)."""
    points = analysis.singular.points
    if not len(points):
        return float("inf"), []
    center = np.asarray(square.center, dtype=float)
    gaps = np.abs(points - center).max(axis=1) - square.half
    contacts = _contacts("singular", center, points, gaps, tol, split=max(0.05 * square.edge, 4 * tol))
    if contacts:
        probe = 2e-3 * analysis.rho_max + tol
        beyond = np.array([np.add(c["point"], probe * np.asarray(SIDES[c["side"]][0])) for c in contacts])
        _, _, count = workspace.section_ik(beyond[:, 0], beyond[:, 1])
        for c, n in zip(contacts, count, strict=True):
            if n == 0:
                c["kind"] = "boundary"
    return float(gaps.min()), contacts


def _level(kinv, kmin: float, square, tol: float, rays: int) -> tuple[float, list[dict]]:
    """Gap to the sublevel set ``k^-1 <= kmin`` and the contacts with it: along ``rays`` rays per side, the first
    Chebyshev distance ``s`` from the centre (``|s - half| <= width``) where ``kinv`` drops to ``kmin``, bisected."""
    center = np.asarray(square.center, dtype=float)
    half = square.half
    width = max(4 * tol, 0.02 * half)
    t = np.linspace(-1.0, 1.0, rays)
    normal = np.array([n for n, _ in SIDES.values()])  # (4, 2)
    tangent = np.array([u for _, u in SIDES.values()])
    direction = (normal[:, None, :] + t[None, :, None] * tangent[:, None, :]).reshape(-1, 2)  # (4 rays, 2)

    def at(s: np.ndarray) -> np.ndarray:  # s: (m,) per ray or (m, k) samples per ray
        pts = center + s[..., None] * (direction if s.ndim == 1 else direction[:, None, :])
        return kinv(pts[..., 0].ravel(), pts[..., 1].ravel()).reshape(s.shape)

    s = half + np.linspace(-width, width, RAY_SAMPLES)
    values = at(np.broadcast_to(s, (len(direction), RAY_SAMPLES)).copy())
    bad = values <= kmin
    hit = bad.any(axis=1)
    first = np.argmax(bad, axis=1)
    gaps = np.full(len(direction), np.inf)
    gaps[hit & (first == 0)] = -width  # crossed already at the inner end of the ray
    todo = np.flatnonzero(hit & (first > 0))
    lo, hi = s[first[todo] - 1], s[first[todo]]
    for _ in range(60):
        if not len(todo) or (hi - lo).max() <= 1e-3 * tol:  # the gap to a thousandth of the tolerance
            break
        mid = (lo + hi) / 2
        sub = direction[todo]
        pts = center + mid[:, None] * sub
        ok = kinv(pts[:, 0], pts[:, 1]) > kmin
        lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
    gaps[todo] = (lo + hi) / 2 - half
    finite = np.isfinite(gaps)
    points = center + (half + np.where(finite, gaps, 0.0))[:, None] * direction
    contacts = _contacts("kmin", center, points[finite], gaps[finite], tol, split=2.5 * 2 * half / (rays - 1))
    return float(gaps.min()), contacts


def _limits_of(name: str, square, analysis, workspace, tol: float, kinv=None, inside=None, rays: int = RAYS) -> dict:
    """The entry of :func:`square_limits` for one square."""
    entry = {"square": name, "edge": float(square.edge), "tolerance": float(tol), "gaps": {}, "limits": [],
             "contacts": []}
    if square.edge <= 0:
        entry["center"] = None
        return entry
    center = np.asarray(square.center, dtype=float)
    entry["center"] = [float(center[0]), float(center[1])]
    contacts = []
    entry["gaps"]["singular"], found = _singular(analysis, square, workspace, tol)
    contacts += found
    if kinv is not None:
        entry["gaps"]["kmin"], found = _level(kinv, analysis.kmin, square, tol, rays)
        contacts += found
    axis = float(center[0] - square.half)
    entry["gaps"]["axis"] = axis
    if axis <= tol:
        contacts.append({"kind": "axis", "side": "left", "point": [0.0, float(center[1])], "gap": axis})
    if inside is not None and inside.edge > 0:
        a, b = np.array(square.bounds), np.array(inside.bounds)
        room = np.array([a[0] - b[0], b[1] - a[1], a[2] - b[2], b[3] - a[3]])
        entry["gaps"]["regular"] = float(room.min())
        mids = [(a[0], center[1]), (a[1], center[1]), (center[0], a[2]), (center[0], a[3])]
        for k, side in enumerate(SIDES):
            if room[k] <= tol:
                contacts.append({"kind": "regular", "side": side, "point": [float(v) for v in mids[k]],
                                 "gap": float(room[k])})
    entry["contacts"] = sorted(contacts, key=lambda c: (KINDS.index(c["kind"]), list(SIDES).index(c["side"]),
                                                        c["point"]))
    entry["limits"] = [k for k in KINDS if any(c["kind"] == k for c in contacts)]
    return entry


def square_limits(analysis, rays: int | None = None) -> dict[str, dict]:
    """What limits the squares of ``analysis``: per square, the gaps to each obstacle set its search avoided, the
    kinds of limit it touches and the touching points.

    Parameters
    ----------
    analysis : Analysis
    rays : int, optional
        Rays per side along which the level curve ``k^-1 = kmin`` is located (default :data:`RAYS` for a DH design,
        :data:`CHAIN_RAYS` for a robot chain).

    Returns
    -------
    dict
        ``"regular"``, ``"rdw"`` and, when the analysis computed the RDW under both rules, ``"rdw_other"``; each
        ``{"square", "rule", "edge", "center", "tolerance", "gaps", "limits", "contacts"}`` where ``gaps`` maps
        ``"singular"``, ``"kmin"``, ``"axis"`` (and ``"regular"``, paper's method) to the gap, ``limits`` lists the
        kinds of :data:`KINDS` touched, and ``contacts`` holds ``{"kind", "side", "point": [rho, z], "gap"}``, one
        per run of touching points along a side. Plain data (JSON-ready).

    Examples
    --------
    >>> from orthorobots import preset
    >>> from orthorobots.analysis.pipeline import analyze
    >>> limits = square_limits(analyze(preset("fig4-C"), resolution=32))
    >>> limits["regular"]["limits"], limits["rdw"]["limits"]
    (['boundary'], ['kmin'])
    """
    workspace = _fast_workspace(analysis)
    tol = float(analysis.tolerance)
    if rays is None:
        rays = RAYS if analysis.design is not None else CHAIN_RAYS
    out = {"regular": {**_limits_of("regular", analysis.regular, analysis, workspace, tol), "rule": None}}
    inside = analysis.regular if analysis.method == "paper" else None
    rules = [("rdw", analysis.posture, analysis.rdw)]
    if analysis.rdw_other is not None:
        rules.append(("rdw_other", "any" if analysis.posture == "fixed" else "fixed", analysis.rdw_other))
    for name, rule, square in rules:
        kinv = rule_kinv(analysis, rule)
        entry = _limits_of(name, square, analysis, workspace, tol, kinv=kinv, inside=inside, rays=rays)
        out[name] = {**entry, "rule": rule}
    return out

"""What the page draws of a :class:`~orthorobots.analysis.geometry.SectionGeometry`: the same geometry, compact.

A move of a slider sends one of these, so it is small and quick to encode, to parse and to draw: the polylines and
polygons of the geometry are simplified to a fraction of a pixel of the page (:data:`TOLERANCE`) and sent as flat
lists of integers on a grid of :data:`STEPS` steps per ``rho_max`` (``unit`` in the answer), which the page writes
into SVG paths as they are (one ``d`` string per kind, drawn in a group scaled by ``unit``); the ``k^-1`` grid, only
when the page shows the heat map, as bytes (1 to 255 for ``k^-1`` in (0, 1], 0 where no IK solution reaches).  The
squares, their touching points, M0 and the isolated points keep their floats.  The full geometry is the export's
(``api/geometry``: :meth:`SectionGeometry.to_json`).
"""

from __future__ import annotations

import numpy as np

from orthorobots.analysis.geometry import CURVE_KINDS, SectionGeometry

__all__ = ["STEPS", "TOLERANCE", "drawing", "quantized", "simplified"]

#: Grid steps per rho_max of the integer coordinates (a step is about a twentieth of a pixel of the page).
STEPS = 2 ** 14
#: Largest distance (fraction of rho_max) of a dropped vertex from the drawn polyline: about a sixth of a pixel
#: of the page's section, whose rho_max spans some 600 pixels.
TOLERANCE = 1 / 4000
#: Passes of the simplification (each drops at most every other vertex).
PASSES = 3


def _halve(line: np.ndarray, tolerance: float) -> np.ndarray:
    """``line`` without each odd vertex that lies within ``tolerance`` of the chord of its two neighbours (which
    are kept: every dropped vertex is within ``tolerance`` of the result)."""
    if len(line) < 3:
        return line
    a, p, b = line[0:-2:2], line[1:-1:2], line[2::2]
    ab, ap = b - a, p - a
    t = np.clip(np.einsum("ij,ij->i", ap, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0.0, 1.0)
    off = ap - t[:, None] * ab  # from the nearest point of the segment (a, b) to p
    near = np.einsum("ij,ij->i", off, off) <= tolerance * tolerance
    keep = np.ones(len(line), dtype=bool)
    keep[1:-1:2] = ~near
    return line[keep]


def simplified(line: np.ndarray, tolerance: float, passes: int = PASSES) -> np.ndarray:
    """``line`` with, ``passes`` times, the odd vertices dropped that lie within ``tolerance / passes`` of their
    neighbours' segment: every vertex dropped is within ``tolerance`` of the result (each pass moves the polyline
    by at most ``tolerance / passes``), and each pass keeps at least every other vertex.  A few vectorised passes:
    cheaper than Douglas-Peucker on the evenly spaced vertices of the geometry's curves."""
    line = np.asarray(line, dtype=float)
    for _ in range(passes):
        line = _halve(line, tolerance / passes)
    return line


def quantized(line: np.ndarray, rho_max: float, closed: bool = False) -> list[int]:
    """A polyline ``(m, 2)`` simplified (:func:`simplified` to ``TOLERANCE rho_max``) and rounded to the grid of
    :data:`STEPS` per ``rho_max``, as the flat list ``[rho0, z0, rho1, z1, ...]`` of integers (a closed ring
    without its last vertex, the repeat of the first)."""
    q = np.rint(simplified(line, TOLERANCE * rho_max) * (STEPS / rho_max)).astype(np.int64)
    if closed and len(q) > 3 and np.array_equal(q[0], q[-1]):
        q = q[:-1]
    if len(q) > 2:  # vertices that round to the previous one's place
        q = q[np.r_[True, np.any(q[1:] != q[:-1], axis=1)]]
    return q.ravel().tolist()


def _square(square) -> dict:
    return {"center": None if square.center is None else [float(c) for c in square.center], "edge": square.edge,
            "half": square.half, "limits": [{"kind": t.kind, "point": [float(t.point[0]), float(t.point[1])]}
                                            for t in square.limits]}


def drawing(geometry: SectionGeometry, grid: bool = False) -> dict:
    """The page's drawing of ``geometry`` (see the module notes), with the ``k^-1`` grid when ``grid``.

    Examples
    --------
    >>> from orthorobots import preset
    >>> from orthorobots.analysis.pipeline import analyze
    >>> from orthorobots.analysis.geometry import section_geometry
    >>> d = drawing(section_geometry(analyze(preset("fig12-C"), backend="closed-form")))
    >>> d["unit"] == 8.0 / STEPS, sorted(d["curves"]), [r["count"] for r in d["regions"]]
    (True, ['boundary', 'kmin', 'kmin_other', 'singular'], [4])
    """
    summary = geometry.summary
    rho_max = float(summary["rho_max"])
    out = {"summary": summary, "unit": rho_max / STEPS,
           "curves": {k: [quantized(line, rho_max) for line in geometry.curves[k]] for k in CURVE_KINDS},
           "regions": [{"count": int(n), "rings": [quantized(ring, rho_max, closed=True) for polygon in polygons
                                                   for ring in polygon]}
                       for n, polygons in geometry.regions.items()],
           "isolated": np.asarray(geometry.isolated, dtype=float).tolist(),
           "squares": {k: _square(v) for k, v in geometry.squares.items()},
           "m0": None if geometry.m0 is None else [float(v) for v in geometry.m0]}
    if grid:
        rho, z = np.asarray(geometry.kinv_rho, dtype=float), np.asarray(geometry.kinv_z, dtype=float)
        kinv = np.clip(np.asarray(geometry.kinv, dtype=float), 0.0, 1.0)
        values = np.where(kinv > 0, np.maximum(np.rint(255 * kinv), 1), 0).astype(np.uint8)  # 0: unreachable
        out["kinv"] = {"rho0": float(rho[0]), "z0": float(z[0]), "rho_step": float(rho[1] - rho[0]),
                       "z_step": float(z[1] - z[0]), "nr": len(rho), "nz": len(z), "values": values.ravel().tolist()}
    return out

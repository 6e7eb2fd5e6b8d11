"""Iso-eta maps of a sweep (the paper's Figures 7-11) on one colour scale for every type.

What is drawn, and how it relates to the computed numbers:

- G and H (a grid of the plane): the grid values are resampled for drawing on a finer mesh by monotone piecewise
  cubic interpolation (scipy's ``PchipInterpolator`` along each axis; linear below 4 points per axis).
  The values at the grid nodes are the computed ones; the nodes where no RDW exists (eta = 0) are drawn in their own
  colour, bounded by the zero level of their signed distance, smoothed over one grid step wherever that keeps every
  node on its side (so every eta = 0 node is in that colour and no other node is, and the cliff is drawn as a smooth
  curve rather than the grid's staircase); the interpolation of eta does not use those nodes (so no false
  0 < eta < 0.2 bands appear along the cliff).
- B1, C and E (scale-invariant: eta depends on y/x only): the map is the ratio curve, linear in the angle between
  the computed ratios and held at the end values out to the edges of the type's angle range, evaluated at every
  point of a fine mesh, so the whole plane of the type is filled; iso-eta lines are rays through the origin.
- A proved sweep (``sweep --prove``): the computed points that are not proved are marked, refuted ones (a witness
  contradicts a square) apart from undecided ones (box budget used up) and from those not proved yet; the legend
  counts each kind, or says that every computed point is proved (:func:`proof_marks`).
"""

from __future__ import annotations

import contourpy
import numpy as np
from matplotlib.colors import BoundaryNorm
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Polygon
from scipy.interpolate import PchipInterpolator
from scipy.ndimage import distance_transform_edt, gaussian_filter

from orthorobots.figures.common import PAPER_CLAIMS, hex_color
from orthorobots.sweep.proofs import PROOF_PENDING, REFUTED, UNDECIDED, point_status
from orthorobots.sweep.store import DONE

__all__ = ["ETA_LEVELS", "ETA_MAX", "map_field", "plot_map", "proof_marks"]

#: The one eta colour scale of every map: 0 to 0.6 in steps of 0.05.
ETA_MAX = 0.6
ETA_LEVELS = np.round(np.arange(0.0, ETA_MAX + 1e-9, 0.05), 10)
#: Mesh nodes per axis of the drawn map.
DRAW_CELLS = 301


def _nearest_fill(values: np.ndarray, good: np.ndarray) -> np.ndarray:
    """``values`` with every node outside ``good`` replaced by the value of the nearest ``good`` node."""
    if good.all() or not good.any():
        return values
    _, (rows, cols) = distance_transform_edt(~good, return_indices=True)
    return values[rows, cols]


def _resample(coarse: np.ndarray, values: np.ndarray, fine: np.ndarray) -> np.ndarray:
    """``values`` on the ``coarse x coarse`` grid, resampled on ``fine x fine`` (rows: y, columns: x): monotone
    piecewise cubic (pchip) along each axis in turn, linear below 4 nodes. Exact at the nodes."""
    if len(coarse) >= 4:
        return PchipInterpolator(coarse, PchipInterpolator(coarse, values, axis=1)(fine), axis=0)(fine)
    rows = np.stack([np.interp(fine, coarse, row) for row in values])
    return np.stack([np.interp(fine, coarse, col) for col in rows.T], axis=1)


def map_field(result, cells: int = DRAW_CELLS):
    """The map as drawn: ``(x, y, eta, no_rdw, missing)`` on a ``cells x cells`` mesh of ``[LO, HI]^2``.

    ``eta`` is the interpolated positive eta (NaN outside the type); ``no_rdw`` and ``missing`` are fields above 1/2
    exactly around the nodes whose computed eta is 0, or which are not computed or failed (boundary half-way between
    nodes); each is drawn where it exceeds 1/2, over ``eta``. See the module docstring.
    """
    sp = result.space
    lo, hi = result.options.range
    values = np.linspace(lo, hi, cells)
    xx, yy = np.meshgrid(values, values)
    data = result.data
    done = data.status == DONE
    allowed = sp.allowed(xx, yy)
    if not done.any():
        return xx, yy, np.full(xx.shape, np.nan), np.zeros(xx.shape), np.ones(xx.shape)
    if sp.scale_invariant:
        phi = np.arctan2(data.points[done, 1], data.points[done, 0])
        order = np.argsort(phi)
        phi, eta = phi[order], data.eta[done][order]
        positive = eta > 0
        fill = np.interp(phi, phi[positive], eta[positive]) if positive.any() else eta
        at = np.arctan2(yy, xx)
        field = np.interp(at, phi, fill)  # held at the end values beyond the first and last ratio
        no_rdw = np.interp(at, phi, (~positive).astype(float))
        missing = np.zeros(xx.shape)
    else:
        n = result.options.grid
        coarse = np.linspace(lo, hi, n)
        step = (hi - lo) / (n - 1)
        grid_eta = np.full((n, n), np.nan)
        cols = np.rint((data.points[done, 0] - lo) / step).astype(int)
        rows = np.rint((data.points[done, 1] - lo) / step).astype(int)
        grid_eta[rows, cols] = data.eta[done]
        positive = np.isfinite(grid_eta) & (grid_eta > 0)
        zero = np.isfinite(grid_eta) & (grid_eta <= 0)
        filled = _nearest_fill(np.where(positive, grid_eta, 0.0), positive)
        field = _resample(coarse, filled, values)
        field = np.clip(field, filled.min(), filled.max())

        def share(mask):
            """A field above 1/2 exactly on the side of the ``mask`` nodes: the signed distance (grid steps) to the
            boundary half-way between nodes, smoothed (Gaussian, one step) where that keeps every node's side, then
            interpolated. So the boundary is a smooth curve instead of the grid's staircase."""
            if not mask.any():
                return np.zeros(xx.shape)
            signed = np.where(mask, distance_transform_edt(mask) - 0.5, 0.5 - distance_transform_edt(~mask))
            smooth = gaussian_filter(signed, sigma=1.0, mode="nearest")
            kept = np.where(np.sign(smooth) == np.sign(signed), smooth, 0.05 * np.sign(signed))
            return 0.5 + _resample(coarse, kept, values)

        no_rdw = share(zero)
        missing = share(~(positive | zero))
        if not positive.any():
            field = np.full(xx.shape, np.nan)
    eta = np.where(allowed, field, np.nan)
    return xx, yy, eta, np.where(allowed, no_rdw, 0.0), np.where(allowed, missing, 0.0)


def _on_edge(point, lo: float, hi: float) -> bool:
    return any(min(abs(v - lo), abs(v - hi)) <= 1e-3 * (hi - lo) for v in point)


def _on_ray(point, lo: float, hi: float) -> tuple[float, float]:
    """A point of the ray through ``point`` inside the frame (eta is the same along it)."""
    x, y = point
    f = 0.9 * hi / max(abs(x), abs(y))
    return x * f, y * f


#: The marks of the points not proved: (code, legend text, marker, colour name, size).
_PROOF_MARKS = ((REFUTED, "proof refuted (a witness contradicts a square)", "X", "PROOF_REFUTED", 8),
                (UNDECIDED, "proof undecided (box budget used up)", "D", "PROOF_UNDECIDED", 6),
                (PROOF_PENDING, "not proved yet", "s", "NO_RDW", 6))


def proof_marks(ax, result, handles: dict) -> None:
    """Mark the computed points of a proved sweep that are not proved, on ``ax``, and name each kind (with its
    count) in ``handles``; with every computed point proved, one legend entry says so.  A sweep never proved draws
    nothing. Points of a scale-invariant type are drawn on their ray, as the best grid ratio is."""
    data = result.data
    if data.proof_status is None:
        return
    done = data.status == DONE
    codes = point_status(data.proof_status)
    lo, hi = result.options.range
    for code, text, marker, color, size in _PROOF_MARKS:
        where = np.flatnonzero(done & (codes == code))
        if not len(where):
            continue
        points = np.array([_on_ray(p, lo, hi) if result.space.scale_invariant else p for p in data.points[where]])
        h, = ax.plot(points[:, 0], points[:, 1], marker=marker, markersize=size, color=hex_color(color),
                     markeredgecolor="black", markeredgewidth=0.8, linestyle="none", clip_on=False, zorder=9)
        handles[f"{text}: {len(where)} point{'s' if len(where) > 1 else ''}"] = h
    if done.any() and not np.isin(codes[done], [code for code, *_ in _PROOF_MARKS]).any():
        budget = (data.proof or {}).get("max_boxes")
        handles[f"every computed point proved (interval arithmetic, ≤ {budget} boxes per square)"] = \
            Line2D([], [], linestyle="none")


def plot_map(result, best=None, claim: dict | bool | None = True) -> Figure:
    """Iso-eta map of a sweep (the paper's Figs. 7-11) on the colour scale 0-0.6.

    Parameters
    ----------
    result : SweepResult
    best : BestDesign, optional
        The optimiser's answer, marked by a star.
    claim : dict, True or None
        The paper's statement ``{"eta", "where", "ratio"}`` drawn as a dashed ray; True (default) takes the type's
        entry of :data:`~orthorobots.figures.common.PAPER_CLAIMS`; None draws none.

    Returns
    -------
    matplotlib.figure.Figure
        Filled iso-eta bands, lines every 0.05 labelled every 0.1, eta = 0 in its own colour, the best grid design
        and the optimiser's, the paper's claimed optimum, the points not proved of a proved sweep
        (:func:`proof_marks`); legend below the axes.
    """
    sp = result.space
    lo, hi = result.options.range
    if claim is True:
        claim = PAPER_CLAIMS.get(sp.kind)
    xx, yy, eta, no_rdw, missing = map_field(result)
    fig = Figure(figsize=(6.6, 7.4), layout="constrained")
    ax = fig.add_subplot()
    handles: dict = {}
    norm = BoundaryNorm(ETA_LEVELS, 256, extend="max")
    finite = np.isfinite(eta)
    if finite.any():
        filled = ax.contourf(xx, yy, eta, levels=ETA_LEVELS, cmap="viridis", norm=norm, extend="max", zorder=0)
    else:
        from matplotlib.cm import ScalarMappable

        filled = ScalarMappable(norm=norm, cmap="viridis")
        ax.text(0.5, 0.5, "no computed point", transform=ax.transAxes, ha="center", va="center")
    fig.colorbar(filled, ax=ax, label="η = a_RDW / ρmax (one scale for every type)", ticks=ETA_LEVELS[::2],
                 shrink=0.85)
    if (no_rdw > 0.5).any():
        ax.contourf(xx, yy, no_rdw, levels=[0.5, max(1.5, no_rdw.max() + 1)], colors=[hex_color("NO_RDW")], zorder=2)
        handles["η = 0: no RDW"] = Patch(facecolor=hex_color("NO_RDW"))
    visible = np.where((no_rdw > 0.5) | (missing > 0.5), np.nan, eta)  # no lines under the grey and white
    if np.isfinite(visible).any():
        lines = ax.contour(xx, yy, visible, levels=ETA_LEVELS[1:], colors="white", linewidths=0.5, zorder=1)
        labelled = [v for v in ETA_LEVELS[2::2] if np.nanmin(visible) < v < np.nanmax(visible)]
        # one label per labelled level: on a ray, towards the far corner; on a curve, the middle of its longest piece
        gen = contourpy.contour_generator(x=xx[0], y=yy[:, 0], z=visible)
        inner = lo + 0.05 * (hi - lo), hi - 0.08 * (hi - lo)
        manual, kept = [], []
        for v in labelled:
            segs = [seg for seg in gen.lines(v) if len(seg) > 1]
            if not segs:
                continue
            if sp.scale_invariant:
                pts = np.concatenate(segs)
            else:
                pts = max(segs, key=lambda seg: np.hypot(*np.diff(seg, axis=0).T).sum())
            ok = (pts > inner[0]).all(axis=1) & (pts < inner[1]).all(axis=1)
            pts = pts[ok] if ok.any() else pts
            manual.append(tuple(pts[np.argmax(pts.sum(axis=1))] if sp.scale_invariant else pts[len(pts) // 2]))
            kept.append(v)
        if kept:
            ax.clabel(lines, levels=kept, fmt="%.2f", fontsize=7, manual=manual)
    if (missing > 0.5).any():
        ax.contourf(xx, yy, missing, levels=[0.5, max(1.5, missing.max() + 1)], colors=["white"], zorder=2)
        handles["not computed or failed"] = Patch(facecolor="white", edgecolor="0.5")
    if sp.kind == "B1":
        ax.add_patch(Polygon([(lo, lo), (hi, hi), (lo, hi)], closed=True, facecolor="0.94", edgecolor="none",
                             zorder=2))
        ax.text(lo + 0.3 * (hi - lo), lo + 0.72 * (hi - lo), "type B2 (d3 < d4):\nnot type B1, not swept",
                ha="center", va="center", fontsize=9, color="0.2", zorder=3)
        h, = ax.plot([lo, hi], [lo, hi], color=hex_color("SINGULAR"), linewidth=1.2, zorder=3)
        handles["B1/B2 transition d3 = d4"] = h
    if claim is not None:
        if claim.get("ratio") is not None:
            ratio = claim["ratio"]
            x = np.array([lo, min(hi, hi / ratio)])
            h, = ax.plot(x, ratio * x, color="black", linestyle=(0, (5, 3)), linewidth=1.3, zorder=4)
        else:
            h = Line2D([], [], linestyle="none")
        where = f"at {claim['where']}" if claim.get("ratio") is not None else f"(where: {claim['where']})"
        handles[f"paper: best η ≈ {claim['eta']:.2f} {where}"] = h
    point, value = result.best()
    edge_note = " — on the range edge: η may grow beyond"
    if np.isfinite(value):
        if sp.scale_invariant:
            ratio = point[1] / point[0]
            ray = np.array([lo, min(hi, hi / ratio)])
            ax.plot(ray, ray * ratio, color="white", linestyle=":", linewidth=1.4, zorder=4)
            label = f"best grid ratio {sp.axes[1]}/{sp.axes[0]} = {ratio:.3f}: η = {value:.3f} (dotted ray)"
            shown = _on_ray(point, lo, hi)
        else:
            label = f"best grid design η = {value:.3f} at ({point[0]:.3g}, {point[1]:.3g})"
            label += edge_note if _on_edge(point, lo, hi) else ""
            shown = point
        h, = ax.plot(*shown, marker="o", markersize=11, color="white", markeredgecolor="black", linestyle="none",
                     clip_on=False, zorder=10)
        handles[label] = h
    proof_marks(ax, result, handles)
    if best is not None:
        bx, by = best.point
        if sp.scale_invariant:
            label = f"optimiser: η = {best.eta:.3f} at {sp.axes[1]}/{sp.axes[0]} = {by / bx:.3f}"
            shown = _on_ray(best.point, lo, hi)
        else:
            label = f"optimiser: η = {best.eta:.3f} at ({bx:.3g}, {by:.3g})"
            label += edge_note if _on_edge(best.point, lo, hi) else ""
            shown = best.point
        h, = ax.plot(*shown, marker="*", markersize=14, color=hex_color("OPTIMUM"), markeredgecolor="black",
                     linestyle="none", clip_on=False, zorder=11)
        handles[label] = h
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_aspect("equal")
    for axis, name in zip((ax.xaxis, ax.yaxis), sp.axes, strict=True):
        axis.set_label_text(f"{name} (any length unit)" if sp.scale_invariant else f"{name} / r3")
    o = result.options
    fixed = ", ".join(f"{k} = {v:g}" for k, v in sp.fixed.items())
    title = f"Type {sp.kind}: iso-η for k⁻¹min = {o.kmin:g}" + (f", {fixed}" if fixed else "")
    if sp.scale_invariant:
        title += (f"\nη depends on {sp.axes[1]}/{sp.axes[0]} only: map drawn from {o.grid} computed ratios "
                  "(linear in the angle)")
    else:
        title += f"\n{o.grid} × {o.grid} grid, drawn resampled (pchip); η = 0 edge smoothed"
    ax.set_title(title, fontsize=9)
    note = "markers of ratios are drawn on their ray (η is the same all along it)" if sp.scale_invariant else None
    fig.legend(list(handles.values()), list(handles.keys()), loc="outside lower center", fontsize=7.5, ncol=1,
               frameon=False, title=note, title_fontsize=7)
    return fig


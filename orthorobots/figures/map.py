"""Iso-eta maps of a sweep (the paper's Figures 7-11) on one colour scale for every type.

What is drawn, and how it relates to the computed numbers (:mod:`orthorobots.figures._mapfield` holds the data):

- G and H (a grid of the plane): the computed values at the grid nodes, the points of the eta = 0 boundary (located
  by bisection of the exact criterion along the grid lines) and the crests of eta between nodes (searched along the
  grid rows with the sweep's own evaluation), interpolated linearly on a Delaunay triangulation: filled iso-eta
  bands and lines every 0.05. The designs without RDW are drawn in their own colour, bounded by the bisected
  boundary; nodes not computed (or failed) are white.
- B1, C and E (scale-invariant: eta depends on y/x only): the ratio curve, linear in the angle between the computed
  ratios (and the bisected eta = 0 boundary), held at the end values out to the edges of the type's angle range;
  bands are exact wedges and iso-eta lines rays through the origin.
- A proved sweep (``sweep --prove``): the computed points that are not proved are marked, refuted ones (a witness
  contradicts a square) apart from undecided ones (box budget used up) and from those not proved yet; the legend
  counts each kind, or says that every computed point is proved (:func:`proof_marks`).
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.cm import ScalarMappable
from matplotlib.colors import BoundaryNorm
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Polygon, Rectangle

from orthorobots.figures._mapfield import GridField, RatioField, grid_field, ratio_field
from orthorobots.figures.common import PAPER_CLAIMS, hex_color
from orthorobots.sweep.proofs import PROOF_PENDING, REFUTED, UNDECIDED, point_status
from orthorobots.sweep.store import DONE

__all__ = ["ETA_LEVELS", "ETA_MAX", "map_field", "plot_map", "proof_marks"]

#: The one eta colour scale of every map: 0 to 0.6 in steps of 0.05.
ETA_MAX = 0.6
ETA_LEVELS = np.round(np.arange(0.0, ETA_MAX + 1e-9, 0.05), 10)
#: Mesh nodes per axis of :func:`map_field`.
DRAW_CELLS = 301
CMAP = "viridis"


def _field(result, best=None):
    return ratio_field(result, best) if result.space.scale_invariant else grid_field(result, best)


def map_field(result, cells: int = DRAW_CELLS, best=None):
    """The map sampled on a ``cells x cells`` mesh of ``[LO, HI]^2``: ``(x, y, eta, no_rdw, missing)``.

    ``eta`` is the drawn (linearly interpolated) eta, NaN outside the type or where there is no RDW; ``no_rdw`` and
    ``missing`` are 1 where the map shows no RDW, or a node not computed (within half a grid step), and 0 elsewhere.
    """
    from matplotlib.tri import LinearTriInterpolator

    lo, hi = result.options.range
    values = np.linspace(lo, hi, cells)
    xx, yy = np.meshgrid(values, values)
    allowed = result.space.allowed(xx, yy)
    if not (result.data.status == DONE).any():
        return xx, yy, np.full(xx.shape, np.nan), np.zeros(xx.shape), allowed.astype(float)
    field = _field(result, best)
    if isinstance(field, RatioField):
        at = np.arctan2(yy, xx)
        zero = np.zeros(xx.shape, dtype=bool)
        for a, b in field.zero_spans():
            zero |= (at >= a) & (at <= b)
        eta = np.where(zero, np.nan, field.at(at))
        missing = np.zeros(xx.shape, dtype=bool)
    else:
        missing = np.zeros(xx.shape, dtype=bool)
        for x, y in field.missing:
            missing |= (np.abs(xx - x) <= field.step / 2) & (np.abs(yy - y) <= field.step / 2)
        if len(field.x) >= 3:
            tri, data = field.triangulation()
            eta = np.ma.filled(LinearTriInterpolator(tri, data)(xx, yy), np.nan)
        else:
            eta = np.full(xx.shape, np.nan)
        zero = ~np.isfinite(eta) & ~missing
    eta = np.where(allowed & ~missing, eta, np.nan)
    return xx, yy, eta, (allowed & zero & ~missing).astype(float), (allowed & missing).astype(float)


def _on_edge(point, lo: float, hi: float) -> bool:
    """Within half a percent of the range from its edge (an optimiser's answer stops that close to it)."""
    return any(min(abs(v - lo), abs(v - hi)) <= 5e-3 * (hi - lo) for v in point)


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


def _wedge(a: float, b: float, radius: float) -> np.ndarray:
    """The wedge of angles ``[a, b]`` from the origin out to ``radius`` (beyond the frame; the axes clip it)."""
    t = np.linspace(a, b, max(2, int(np.ceil((b - a) / 0.02)) + 1))
    return np.vstack([[0.0, 0.0], np.column_stack([radius * np.cos(t), radius * np.sin(t)])])


def _band_colours(norm, cmap_name: str):
    from matplotlib import colormaps

    cmap = colormaps[cmap_name]
    return [cmap(norm(low + 1e-9)) for low in ETA_LEVELS] + [cmap(norm(ETA_MAX + 1.0))]


def _draw_ratio_map(ax, field: RatioField, norm, lo: float, hi: float, handles: dict) -> None:
    radius = 3 * hi
    colours = _band_colours(norm, CMAP)
    bounds = [*ETA_LEVELS, np.inf]
    for k in range(len(bounds) - 1):
        for a, b in field.band(bounds[k], bounds[k + 1]):
            ax.add_patch(Polygon(_wedge(a, b, radius), closed=True, facecolor=colours[k], edgecolor=colours[k],
                                 linewidth=0.3, zorder=0))
    for a, b in field.zero_spans():
        ax.add_patch(Polygon(_wedge(a, b, radius), closed=True, facecolor=hex_color("NO_RDW"),
                             edgecolor=hex_color("NO_RDW"), linewidth=0.3, zorder=2))
    if field.zero_spans():
        handles["η = 0: no RDW" + (" (boundary bisected)" if field.exact else "")] = Patch(
            facecolor=hex_color("NO_RDW"))
    for level in ETA_LEVELS[1:]:
        for a in field.crossings(level):
            ax.plot([0, radius * math.cos(a)], [0, radius * math.sin(a)], color="white", linewidth=0.5, zorder=1)
            if abs(level * 10 - round(level * 10)) < 1e-9:  # every 0.1
                end = 0.93 * hi / max(abs(math.cos(a)), abs(math.sin(a)))
                x, y = end * math.cos(a), end * math.sin(a)
                if lo < x < hi and lo < y < hi:
                    ax.text(x, y, f"{level:.2f}", rotation=math.degrees(a), rotation_mode="anchor", ha="center",
                            va="center", fontsize=7, color="white", zorder=3,
                            bbox={"facecolor": "none", "edgecolor": "none"})


def _draw_grid_map(ax, field: GridField, norm, lo: float, hi: float, handles: dict):
    """Bands and lines of a G or H map; returns the filled contour set (None when there are too few points)."""
    if len(field.zero):
        ax.add_patch(Rectangle((lo, lo), hi - lo, hi - lo, facecolor=hex_color("NO_RDW"), edgecolor="none", zorder=0))
        handles["η = 0: no RDW" + (" (boundary bisected)" if field.exact else "")] = Patch(
            facecolor=hex_color("NO_RDW"))
    filled = None
    if len(field.x) >= 3:
        tri, values = field.triangulation()
        if (~tri.mask).any():
            filled = ax.tricontourf(tri, values, levels=ETA_LEVELS, cmap=CMAP, norm=norm, extend="max", zorder=1)
            lines = ax.tricontour(tri, values, levels=ETA_LEVELS[1:], colors="white", linewidths=0.5, zorder=2)
            _label_lines(ax, lines, lo, hi)
    for x, y in field.missing:
        ax.add_patch(Rectangle((x - field.step / 2, y - field.step / 2), field.step, field.step, facecolor="white",
                               edgecolor="none", zorder=3))
    if len(field.missing):
        handles["not computed or failed"] = Patch(facecolor="white", edgecolor="0.5")
    crest = field.kind == "crest"
    if crest.any():
        h, = ax.plot(field.x[crest], field.y[crest], linestyle="none", marker="o", markersize=2.2,
                     markerfacecolor="white", markeredgecolor="0.25", markeredgewidth=0.4, zorder=4)
        handles["crest of η searched between grid nodes (dots)"] = h
    return filled


def _label_lines(ax, lines, lo: float, hi: float) -> None:
    """One label per level every 0.1, on the level's longest line inside the frame: its middle for the first label,
    then the point of the line farthest from the labels already placed (so steep, crowded levels stay legible)."""
    inner = lo + 0.05 * (hi - lo), hi - 0.08 * (hi - lo)
    manual, kept = [], []
    for level, path in zip(lines.levels, lines.get_paths(), strict=True):
        if abs(level * 10 - round(level * 10)) > 1e-9:
            continue
        pieces = [p for p in path.to_polygons(closed_only=False) if len(p) > 1]
        if not pieces:
            continue
        pts = max(pieces, key=lambda p: np.hypot(*np.diff(p, axis=0).T).sum())
        ok = (pts > inner[0]).all(axis=1) & (pts < inner[1]).all(axis=1)
        pts = pts[ok] if ok.any() else pts
        if manual:
            room = np.abs(pts[:, None, :] - np.array(manual)[None]).max(axis=2).min(axis=1)
            manual.append(tuple(pts[int(np.argmax(room))]))
        else:
            manual.append(tuple(pts[len(pts) // 2]))
        kept.append(level)
    if kept:
        ax.clabel(lines, levels=kept, fmt="%.2f", fontsize=7, manual=manual)


def plot_map(result, best=None, claim: dict | bool | None = True, figure: int | None = None) -> Figure:
    """Iso-eta map of a sweep (the paper's Figs. 7-11) on the colour scale 0-0.6.

    Parameters
    ----------
    result : SweepResult
    best : BestDesign, optional
        The optimiser's answer, marked by a star.
    claim : dict, True or None
        The paper's statement ``{"eta", "where", "ratio"}`` drawn as a dashed ray; True (default) takes the type's
        entry of :data:`~orthorobots.figures.common.PAPER_CLAIMS`; None draws none.
    figure : int, optional
        The paper's figure number, put first in the title (``"Fig. 10: ..."``).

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
    fig = Figure(figsize=(6.6, 7.4), layout="constrained")
    ax = fig.add_subplot()
    handles: dict = {}
    norm = BoundaryNorm(ETA_LEVELS, 256, extend="max")
    any_done = bool((result.data.status == DONE).any())
    field = _field(result, best) if any_done else None
    if isinstance(field, RatioField):
        _draw_ratio_map(ax, field, norm, lo, hi, handles)
    elif isinstance(field, GridField):
        _draw_grid_map(ax, field, norm, lo, hi, handles)
    else:
        ax.text(0.5, 0.5, "no computed point", transform=ax.transAxes, ha="center", va="center")
    fig.colorbar(ScalarMappable(norm=norm, cmap=CMAP), ax=ax, label="η = a_RDW / ρmax (one scale for every type)",
                 ticks=ETA_LEVELS[::2], shrink=0.85, extend="max")
    if sp.kind == "B1":
        ax.add_patch(Polygon([(lo, lo), (hi, hi), (lo, hi)], closed=True, facecolor="0.94", edgecolor="none",
                             zorder=5))
        ax.text(lo + 0.3 * (hi - lo), lo + 0.72 * (hi - lo), "type B2 (d3 < d4):\nnot type B1, not swept",
                ha="center", va="center", fontsize=9, color="0.2", zorder=6)
        h, = ax.plot([lo, hi], [lo, hi], color=hex_color("MARK"), linewidth=1.2, linestyle=(0, (1, 1.5)), zorder=6)
        handles["B1/B2 transition d3 = d4"] = h
    if claim is not None:
        if claim.get("ratio") is not None:
            ratio = claim["ratio"]
            x = np.array([lo, min(hi, hi / ratio)])
            h, = ax.plot(x, ratio * x, color="black", linestyle=(0, (5, 3)), linewidth=1.3, zorder=7)
        else:
            h = Line2D([], [], linestyle="none")
        where = f"at {claim['where']}" if claim.get("ratio") is not None else f"(where: {claim['where']})"
        handles[f"paper: best η ≈ {claim['eta']:.2f} {where}"] = h
    _mark_best(ax, result, best, handles, lo, hi)
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_aspect("equal")
    for axis, name in zip((ax.xaxis, ax.yaxis), sp.axes, strict=True):
        axis.set_label_text(f"{name} (any length unit)" if sp.scale_invariant else f"{name} / r3")
    ax.set_title(_title(result, field, figure), fontsize=9)
    note = "markers of ratios are drawn on their ray (η is the same all along it)" if sp.scale_invariant else None
    fig.legend(list(handles.values()), list(handles.keys()), loc="outside lower center", fontsize=7.5, ncol=1,
               frameon=False, title=note, title_fontsize=7)
    return fig


def _title(result, field, figure: int | None) -> str:
    sp, o = result.space, result.options
    fixed = ", ".join(f"{k} = {v:g}" for k, v in sp.fixed.items())
    first = f"iso-η map of type {sp.kind} for k⁻¹min = {o.kmin:g}" + (f", {fixed}" if fixed else "")
    first = f"Fig. {figure}: {first}" if figure is not None else first[0].upper() + first[1:]
    exact = getattr(field, "exact", False)
    zero = "η = 0 edge bisected" if exact else "η = 0 edge half-way between computed points"
    if sp.scale_invariant:
        return (f"{first}\nη depends on {sp.axes[1]}/{sp.axes[0]} only: {o.grid} computed ratios, linear in the "
                f"angle; {zero}")
    crest = ", crests searched" if exact else ""
    return f"{first}\n{o.grid} × {o.grid} grid, linear between computed values; {zero}{crest}"


def _mark_best(ax, result, best, handles: dict, lo: float, hi: float) -> None:
    """The best grid design (white disc) and the optimiser's (star)."""
    sp = result.space
    point, value = result.best()
    edge_note = " — on the range edge: η may grow beyond"
    if np.isfinite(value):
        if sp.scale_invariant:
            ratio = point[1] / point[0]
            ray = np.array([lo, min(hi, hi / ratio)])
            ax.plot(ray, ray * ratio, color="white", linestyle=":", linewidth=1.4, zorder=7)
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

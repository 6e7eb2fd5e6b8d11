"""The layers of a half-section figure, drawn by :func:`orthorobots.figures.section.draw_section`: the singular
curves, the iso-``k^-1`` lines and the level ``k^-1 = kmin``, where each square touches what limits it, the centres and
their labels, and the ``k^-1`` heat map. Private helpers."""

from __future__ import annotations

import contourpy
import numpy as np
from matplotlib.colors import LinearSegmentedColormap
from matplotlib.lines import Line2D

from orthorobots import colors
from orthorobots.analysis.limits import branch_singular
from orthorobots.figures.common import hex_color

__all__ = ["KINV_CMAP", "LIMIT_WIDTH", "THIN_WIDTH", "centre_marks", "centre_style", "contact_label", "draw_contacts",
           "draw_kinv_field", "isolated_singular_points", "kinv_layer", "label_centres", "label_marks", "lighten",
           "singular_layer", "xy"]

#: Marker of each kind of limit (:data:`orthorobots.analysis.limits.KINDS`); the face is the square's colour.
CONTACT_MARKERS = {"boundary": "s", "singular": "D", "kmin": "o", "axis": ">", "regular": "p"}
#: Face colour of the contact markers of each square.
SQUARE_EDGES = {"regular": "REGULAR_EDGE", "rdw": "RDW_EDGE"}
#: The heat map of ``k^-1``: greys from white (0, singular) to a mid grey (1, isotropic), so that every hue of the
#: palette drawn over it keeps its meaning and its contrast.
KINV_CMAP = LinearSegmentedColormap.from_list("kinv_greys", ["#ffffff", "#5f5f5f"])
#: Line widths: the curves that limit the squares are drawn thicker than the others.
LIMIT_WIDTH = 1.8
THIN_WIDTH = 0.7


def lighten(name: str, amount: float) -> str:
    """The named palette colour mixed with white (``amount`` 0: the colour, 1: white), as ``"#rrggbb"``."""
    rgb = np.asarray(getattr(colors, name), dtype=float)
    return colors.to_hex(rgb + (1.0 - rgb) * amount)


def contact_label(square: str, kind: str, kmin: float, rule: str | None, count: int, gap: float = 0.0) -> str:
    """The legend text of the contacts of one square with one kind of limit; a negative least ``gap`` (the paper's
    Steps 4-5 test scan points only) says the square crosses it, and by how much."""
    what = {"boundary": "the workspace boundary", "singular": "a singular curve inside the workspace",
            "kmin": f"k⁻¹ = {kmin:g}" + (" of its IK branch" if rule == "fixed" else ""), "axis": "the axis ρ = 0",
            "regular": "the regular square (paper's Steps 4-5)"}[kind]
    name = "regular square" if square == "regular" else "RDW"
    verb = f"crosses {what} by up to {-gap:.2g}" if gap < 0 else f"touches {what}"
    return f"{name} {verb}" + (f" ({count} points)" if count > 1 else "")


def draw_contacts(ax, limits: dict, scale: float, markersize: float, squares=("regular", "rdw")) -> dict:
    """Mark every contact of :func:`orthorobots.analysis.limits.square_limits` for the named squares; one legend
    entry per square and kind of limit, ``{label: handle}``."""
    handles = {}
    for square in squares:
        entry = limits.get(square)
        if not entry or not entry["contacts"]:
            continue
        face = hex_color(SQUARE_EDGES[square])
        for kind in entry["limits"]:
            mine = [c for c in entry["contacts"] if c["kind"] == kind]
            pts = np.array([c["point"] for c in mine]) / scale
            h, = ax.plot(pts[:, 0], pts[:, 1], linestyle="none", marker=CONTACT_MARKERS[kind],
                         markersize=markersize, markerfacecolor=face, markeredgecolor="white", markeredgewidth=0.9,
                         zorder=11, clip_on=False, gid=f"contact-{square}-{kind}")
            gap = min(c["gap"] for c in mine)
            handles[contact_label(square, kind, limits["kmin"], entry.get("rule"), len(pts), gap)] = h
    return handles


def draw_kinv_field(ax, x, y, field: np.ndarray, scale: float, reachable: np.ndarray | None = None):
    """The ``k^-1`` field as a heat map (:data:`KINV_CMAP`, 0 to 1) under everything else; unreachable nodes blank.
    Returns the mappable for the colour bar."""
    values = np.where(reachable, field, np.nan) if reachable is not None else field
    return ax.pcolormesh(np.asarray(x) / scale, np.asarray(y) / scale, values, cmap=KINV_CMAP, vmin=0.0, vmax=1.0,
                         shading="gouraud", zorder=0, rasterized=True)


#: Offsets (points) tried in turn for a label beside its mark: right, left, above, below, then farther out.
_OFFSETS = ((7, 4), (-7, 4), (7, -12), (-7, -12), (0, 9), (0, -17), (14, 10), (-14, 10), (14, -18), (-14, -18))


def label_marks(ax, marks, fontsize: float = 7.5) -> list:
    """Write each ``(text, (x, y), colour)`` of ``marks`` beside its point, each at the first offset of
    :data:`_OFFSETS` whose drawn box (measured by the renderer, with a margin of 2 points) overlaps neither the
    labels already placed nor the other marks; call it once the axes' limits and aspect are set. Returns the text
    artists."""
    fig = ax.figure
    if not hasattr(fig.canvas, "get_renderer"):
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        FigureCanvasAgg(fig)
    fig.draw_without_rendering()  # the layout (constrained or not) and the aspect fix the scale of the axes
    renderer = fig.canvas.get_renderer()
    pad = 2.0 * fig.dpi / 72.0
    centres = [ax.transData.transform(p) for _, p, _ in marks]
    blocked = [(c[0] - 3 * pad, c[1] - 3 * pad, c[0] + 3 * pad, c[1] + 3 * pad) for c in centres]
    placed, texts = [], []
    for k, (text, point, colour) in enumerate(marks):
        others = placed + blocked[:k] + blocked[k + 1:]  # its own mark is what the offset keeps it beside
        artist = ax.annotate(text, point, xytext=_OFFSETS[0], textcoords="offset points", va="bottom",
                             fontsize=fontsize, color=colour, fontweight="bold", zorder=13, annotation_clip=False,
                             bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.75, "pad": 0.6})
        for dx, dy in _OFFSETS:
            artist.set_horizontalalignment("right" if dx < 0 else "left" if dx > 0 else "center")
            artist.xyann = (dx, dy)
            e = artist.get_window_extent(renderer)
            box = (e.x0 - pad, e.y0 - pad, e.x1 + pad, e.y1 + pad)
            if not any(_overlap(box, other) for other in others):
                break
        else:
            artist.set_horizontalalignment("left")
            artist.xyann = _OFFSETS[0]
            e = artist.get_window_extent(renderer)
            box = (e.x0 - pad, e.y0 - pad, e.x1 + pad, e.y1 + pad)
        placed.append(box)
        texts.append(artist)
    return texts


def _overlap(a, b) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def isolated_singular_points(singular, rho_max: float) -> np.ndarray:
    """``(k, 2)`` isolated points of the singular set, e.g. (4√2, 0) of fig12-E: whole branches mapped to one point
    (image spanning less than ``1e-6 rho_max``) that lie on no curve (farther than ``10 spacing`` from every branch
    that is not itself a point). Coincident points are reported once."""
    pts_all, branch = singular.points, singular.branch
    tiny = 1e-6 * rho_max
    point_branches, centres = [], []
    for b in np.unique(branch):
        pts = pts_all[branch == b]
        if len(pts) and np.ptp(pts, axis=0).max() < tiny:
            point_branches.append(b)
            centres.append(pts.mean(axis=0))
    curves = pts_all[~np.isin(branch, point_branches)]
    out: list[np.ndarray] = []
    for c in centres:
        near_curve = len(curves) and np.abs(curves - c).max(axis=1).min() <= 10 * max(singular.spacing, tiny)
        if not near_curve and all(np.abs(c - o).max() >= tiny for o in out):
            out.append(c)
    return np.array(out).reshape(-1, 2)


def _label_positions(x, y, field, levels, avoid, scale):
    """One point per level on its contour, outside the squares in ``avoid`` if it can, as high as possible."""
    gen = contourpy.contour_generator(x=x, y=y, z=field, line_type=contourpy.LineType.Separate)
    positions = []
    for level in levels:
        lines = gen.lines(level)
        if not lines:
            continue
        pts = np.concatenate(lines) / scale
        free = np.ones(len(pts), dtype=bool)
        for r0, r1, z0, z1 in avoid:
            free &= ~((pts[:, 0] > r0) & (pts[:, 0] < r1) & (pts[:, 1] > z0) & (pts[:, 1] < z1))
        pool = pts[free] if free.any() else pts
        positions.append(tuple(pool[np.argmax(pool[:, 1])]))
    return positions


def _runs(points: np.ndarray, flags: np.ndarray, gap: float):
    """Pieces of one traced branch (``points`` in tracing order) with a constant flag and no jump above ``gap``."""
    if len(points) < 2:
        return
    step = np.abs(np.diff(points, axis=0)).max(axis=1)
    cut = np.flatnonzero((step > gap) | (flags[1:] != flags[:-1])) + 1
    for piece, start in zip(np.split(points, cut), np.r_[0, cut], strict=True):
        if len(piece) > 1:
            yield piece, bool(flags[start])


def singular_layer(ax, analysis, handles: dict, s: float, markersize: float, numbers: bool, branch: str) -> None:
    """The singular curves on top of the squares (they limit them); for a fixed posture, those of the RDW's IK
    branch (:func:`~orthorobots.analysis.limits.branch_singular`) in full colour, the others faint."""
    sc, faint = hex_color("SINGULAR"), lighten("SINGULAR", 0.55)
    sing = analysis.singular
    mine = branch_singular(analysis) if branch else None
    if mine is None:
        pieces = [(line, True) for line in sing.polylines()]
    else:
        pieces = [piece for b in np.unique(sing.branch)
                  for piece in _runs(sing.points[sing.branch == b], mine[sing.branch == b], 3 * sing.spacing)]
    for piece, own in pieces:
        ax.plot(piece[:, 0] / s, piece[:, 1] / s, color=sc if own else faint, zorder=6 if own else 4,
                linewidth=0.75 * LIMIT_WIDTH if own else THIN_WIDTH)
    own_line = Line2D([], [], color=sc, linewidth=0.75 * LIMIT_WIDTH)
    if all(own for _, own in pieces):
        handles["singular curves (det J = 0)" + (f", all of the {branch}" if branch else "")] = own_line
    else:
        handles[f"singular curves of the {branch}"] = own_line
        handles["singular curves of the other IK branches"] = Line2D([], [], color=faint, linewidth=THIN_WIDTH)
    for p in isolated_singular_points(sing, analysis.section.rho_max):
        h, = ax.plot(p[0] / s, p[1] / s, marker="o", markersize=markersize * 1.05, color=sc,
                     markeredgecolor="white", markeredgewidth=0.8, linestyle="none", zorder=11, clip_on=False)
        handles["isolated singular point" + (f" {xy(p)}" if numbers else "")] = h


def kinv_layer(ax, analysis, fine, handles: dict, s: float, kinv_levels, branch: str, squares) -> None:
    """Iso-``k^-1`` lines (thin) and, on top of the squares, the level ``k^-1 = kmin`` of the RDW's rule (thick);
    for a fixed posture also the paper's rule's level, thin and faint, for comparison."""
    kc, kmin = hex_color("KINV_LEVEL"), analysis.kmin
    field = fine.field(getattr(analysis, "posture", "any"))
    x, y = fine.kinv_rho / s, fine.kinv_z / s
    others = [v for v in kinv_levels if abs(v - kmin) > 1e-9 and field.max() > v]
    of = f" of the {branch}" if branch else ""
    if others:
        cs = ax.contour(x, y, field, levels=others, colors=kc, linewidths=THIN_WIDTH, linestyles="dashdot", alpha=0.8,
                        zorder=4)
        avoid = [tuple(np.array(q.bounds) / s) for q in squares if q.edge > 0]
        texts = ax.clabel(cs, fmt="k⁻¹=%.2f", fontsize=6,
                          manual=_label_positions(fine.kinv_rho, fine.kinv_z, field, others, avoid, s))
        for t in texts:
            t.set_zorder(12)
            t.set_bbox({"facecolor": "white", "edgecolor": "none", "alpha": 0.85, "pad": 0.5})
        handles["iso-k⁻¹ " + ", ".join(f"{v:g}" for v in others) + of] = Line2D(
            [], [], color=kc, linewidth=THIN_WIDTH, linestyle="dashdot")
    if branch and fine.kinv.max() > kmin:
        faint = lighten("KINV_LEVEL", 0.45)
        ax.contour(x, y, fine.kinv, levels=[kmin], colors=faint, linewidths=1.0, linestyles="dotted", zorder=4)
        handles[f"k⁻¹ = {kmin:g} of the best IK solution (the paper's rule)"] = Line2D(
            [], [], color=faint, linewidth=1.0, linestyle="dotted")
    if field.max() > kmin:
        ax.contour(x, y, field, levels=[kmin], colors=kc, linewidths=LIMIT_WIDTH, linestyles=[_KMIN_DASH], zorder=7)
        handles[f"k⁻¹ = k⁻¹min = {kmin:g}{of}"] = Line2D([], [], color=kc, linewidth=LIMIT_WIDTH,
                                                          linestyle=_KMIN_DASH)


#: Dash pattern of the level curve ``k^-1 = kmin`` (the singular curves are solid).
_KMIN_DASH = (0, (5, 1.5))


def centre_marks(analysis, layers) -> list[tuple[str, tuple[float, float], str, str, str]]:
    """The centres drawn for ``layers``: ``(legend text, (rho, z), colour, marker, gid)`` of M0 (Step 1), M (the
    regular square's centre) and M_RDW (the RDW's)."""
    marks = []
    m0 = getattr(analysis, "m0", None)  # robot chains have none
    if "m0" in layers and m0 is not None and np.isfinite(m0[0]):
        marks.append(("M0 (Step 1)", tuple(m0), hex_color("M0"), "ring", "M0"))
    if "regular" in layers and analysis.regular.edge > 0:
        marks.append(("M: regular centre", analysis.regular.center, hex_color("REGULAR_EDGE"), "+", "M"))
    if "rdw" in layers and analysis.rdw.edge > 0:
        marks.append(("M_RDW: RDW centre", analysis.rdw.center, hex_color("RDW_EDGE"), "x", "M_RDW"))
    return marks


def centre_style(marker: str, colour: str, size: float) -> dict:
    if marker == "ring":
        return {"marker": "o", "markersize": 1.3 * size, "markerfacecolor": "none", "markeredgecolor": colour,
                "markeredgewidth": 1.8}
    return {"marker": marker, "markersize": 1.2 * size if marker == "+" else size, "color": colour,
            "markeredgewidth": 1.8}


def label_centres(ax, analysis, layers, scale: float = 1.0, fontsize: float = 7.5) -> list:
    """Name M0, M and M_RDW beside their marks without overlaps (:func:`~orthorobots.figures._marks.label_marks`);
    call it once the axes' limits are set."""
    marks = [(text.split(":")[0].split(" ")[0], (p[0] / scale, p[1] / scale), colour)
             for text, p, colour, _, _ in centre_marks(analysis, layers)]
    return label_marks(ax, marks, fontsize=fontsize)


def xy(point) -> str:
    """``"(x, y)"`` to 3 decimals, without negative zeros."""
    return "({:.3f}, {:.3f})".format(*(round(float(v), 3) + 0.0 for v in point))

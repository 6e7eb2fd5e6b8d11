"""The layers of a half-section figure, drawn by :func:`orthorobots.figures.section.draw_section` from the analysis's
:class:`~orthorobots.analysis.geometry.SectionGeometry` (the object ``analyze --export`` writes): the regions of IK
solutions, the singular curves, the iso-``k^-1`` lines and the level ``k^-1 = kmin``, where each square touches what
limits it, the centres and their labels, and the ``k^-1`` heat map. Private helpers."""

from __future__ import annotations

import contourpy
import numpy as np
from matplotlib.colors import LinearSegmentedColormap
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, PathPatch
from matplotlib.path import Path

from orthorobots import colors
from orthorobots.figures.common import hex_color

__all__ = ["KINV_CMAP", "LIMIT_WIDTH", "THIN_WIDTH", "centre_marks", "centre_style", "contact_label", "draw_contacts",
           "draw_kinv_field", "kinv_layer", "label_centres", "label_marks", "lighten", "polyline", "region_layer",
           "region_path", "singular_layer", "xy"]

#: Marker of each kind of limit (:data:`orthorobots.analysis.geometry.KINDS`); the face is the square's colour.
CONTACT_MARKERS = {"boundary": "s", "singular": "D", "isolated": "h", "kmin": "o", "axis": ">", "regular": "p"}
#: Face colour of the contact markers of each square.
SQUARE_EDGES = {"regular": "REGULAR_EDGE", "rdw": "RDW_EDGE", "rdw_other": "RDW_EDGE"}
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


def contact_label(square: str, kind: str, kmin: float, rule: str | None, count: int, gap: float = 0.0,
                  tolerance: float = 0.0) -> str:
    """The legend text of the contacts of one square with one kind of limit; a least ``gap`` below ``-tolerance``
    (the paper's Steps 4-5 test scan points only) says the square crosses it, and by how much."""
    level = f"k⁻¹ = {kmin:g}" + (" of its IK branch" if rule == "fixed" else "")
    what = {"boundary": "the workspace boundary", "singular": "a singular curve inside the workspace",
            "isolated": "an isolated singular point", "kmin": level, "axis": "the axis ρ = 0",
            "regular": "the regular square (paper's Steps 4-5)"}[kind]
    name = {"regular": "regular square", "rdw": "RDW", "rdw_other": "RDW of the other rule"}[square]
    verb = f"crosses {what} by up to {-gap:.2g}" if gap < -tolerance else f"touches {what}"
    return f"{name} {verb}" + (f" ({count} points)" if count > 1 else "")


def draw_contacts(ax, geometry, scale: float, markersize: float, squares=("regular", "rdw")) -> dict:
    """Mark every touching point (:attr:`SquareGeometry.limits <orthorobots.analysis.geometry.SquareGeometry>`)
    of the named squares of ``geometry``; one legend entry per square and kind of limit, ``{label: handle}``."""
    handles = {}
    kmin = float(geometry.summary["kmin"])
    # a crossing is said when it is deeper than what the polylines resolve: an eighth of a grid step (the chords
    # between their vertices, which lie on the exact curves, are within that)
    resolved = float(geometry.kinv_rho[1] - geometry.kinv_rho[0]) / 8
    for square in squares:
        entry = geometry.squares.get(square)
        if entry is None or not entry.limits:
            continue
        face = hex_color(SQUARE_EDGES[square])
        for kind in entry.limited_by:
            mine = [t for t in entry.limits if t.kind == kind]
            pts = np.array([t.point for t in mine]) / scale
            h, = ax.plot(pts[:, 0], pts[:, 1], linestyle="none", marker=CONTACT_MARKERS[kind],
                         markersize=markersize, markerfacecolor=face, markeredgecolor="white", markeredgewidth=0.9,
                         zorder=11, clip_on=False, gid=f"contact-{square}-{kind}")
            gap = min(t.gap for t in mine)
            handles[contact_label(square, kind, kmin, entry.rule, len(pts), gap, resolved)] = h
    return handles


def region_path(polygons, scale: float) -> Path:
    """One compound path of ``polygons`` (each an outer ring then its holes, closed rings), lengths / ``scale``."""
    verts, codes = [], []
    for polygon in polygons:
        for ring in polygon:
            ring = np.asarray(ring, dtype=float) / scale
            if len(ring) < 3:
                continue
            verts.append(ring)
            c = np.full(len(ring), Path.LINETO, dtype=Path.code_type)
            c[0], c[-1] = Path.MOVETO, Path.CLOSEPOLY
            codes.append(c)
    if not verts:
        return Path(np.empty((0, 2)))
    return Path(np.concatenate(verts), np.concatenate(codes))


def region_layer(ax, geometry, handles: dict, s: float) -> Path | None:
    """The regions by number of IK solutions, filled from the geometry's polygons (their vertices on the exact
    change of count); returns the path of the whole workspace (for clipping a heat map), None when it is empty."""
    present = set(geometry.regions)
    if present <= {2, 4}:
        shades = {2: hex_color("TWO_SOLUTIONS"), 4: hex_color("FOUR_SOLUTIONS")}
    else:  # joint limits (robot chains): 1 and 3 solutions occur too
        shades = dict(zip((1, 2, 3, 4), ("#efefef", hex_color("TWO_SOLUTIONS"), "#d3d3d3",
                                         hex_color("FOUR_SOLUTIONS")), strict=True))
    for n, shade in shades.items():
        if n in present:
            ax.add_patch(PathPatch(region_path(geometry.regions[n], s), facecolor=shade, edgecolor="none", zorder=0,
                                   gid=f"region-{n}"))
    for n in sorted(shades, reverse=True):
        if n in present:
            handles[f"{n} IK solution{'s' if n > 1 else ''}"] = Patch(facecolor=shades[n], edgecolor="none")
    return workspace_path(geometry, s)


def workspace_path(geometry, s: float) -> Path | None:
    """The compound path of every region (the reachable half-section), None when there is none."""
    polygons = [p for n in sorted(geometry.regions) for p in geometry.regions[n]]
    return region_path(polygons, s) if polygons else None


def polyline(lines, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """``x, y`` of polylines joined by NaN breaks (one Line2D draws them all), lengths / ``scale``."""
    parts = [np.vstack([np.asarray(line, dtype=float) / scale, [np.nan, np.nan]]) for line in lines if len(line)]
    if not parts:
        return np.empty(0), np.empty(0)
    xy_ = np.concatenate(parts)[:-1]
    return xy_[:, 0], xy_[:, 1]


def draw_kinv_field(ax, x, y, field: np.ndarray, scale: float, clip: Path | None = None):
    """The ``k^-1`` field as a heat map (:data:`KINV_CMAP`, 0 to 1) under everything else, clipped to the path
    ``clip`` (the reachable half-section) when given. Returns the mappable for the colour bar."""
    mesh = ax.pcolormesh(np.asarray(x) / scale, np.asarray(y) / scale, field, cmap=KINV_CMAP, vmin=0.0, vmax=1.0,
                         shading="gouraud", zorder=0, rasterized=True)
    if clip is not None:
        mesh.set_clip_path(clip, ax.transData)
    return mesh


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


def singular_layer(ax, geometry, handles: dict, s: float, markersize: float, numbers: bool, branch: str) -> None:
    """The singular curves on top of the squares (they limit them): the workspace boundary and the singular curves
    inside the workspace, from the geometry; for a fixed posture, those of the RDW's IK branch
    (:attr:`~orthorobots.analysis.geometry.SectionGeometry.of_branch`) in full colour, the others faint. Then the
    isolated singular points."""
    sc, faint = hex_color("SINGULAR"), lighten("SINGULAR", 0.55)
    flags = geometry.of_branch
    widths = {"boundary": LIMIT_WIDTH, "singular": 0.7 * LIMIT_WIDTH}
    names = {"boundary": "workspace boundary (singular, det J = 0)", "singular": "singular curves inside the workspace"}
    others = []
    for kind in ("boundary", "singular"):
        lines = geometry.curves[kind]
        own = [True] * len(lines) if flags is None else list(flags[kind])
        mine = [line for line, f in zip(lines, own, strict=True) if f]
        others += [line for line, f in zip(lines, own, strict=True) if not f]
        if mine:
            ax.plot(*polyline(mine, s), color=sc, linewidth=widths[kind], zorder=6, solid_capstyle="round",
                    gid=f"curve-{kind}")
            handles[names[kind] + (f", of the {branch}" if flags is not None else "")] = Line2D(
                [], [], color=sc, linewidth=widths[kind])
    if others:
        ax.plot(*polyline(others, s), color=faint, linewidth=THIN_WIDTH, zorder=4, gid="curve-other-branches")
        handles["singular curves of the other IK branches"] = Line2D([], [], color=faint, linewidth=THIN_WIDTH)
    for p in geometry.isolated:
        h, = ax.plot(p[0] / s, p[1] / s, marker="o", markersize=markersize * 1.05, color=sc, gid="isolated",
                     markeredgecolor="white", markeredgewidth=0.8, linestyle="none", zorder=10.5, clip_on=False)
        handles["isolated singular point" + (f" {xy(p)}" if numbers else "")] = h


def kinv_layer(ax, geometry, handles: dict, s: float, kinv_levels, branch: str) -> None:
    """Iso-``k^-1`` lines (thin, from the geometry's ``k^-1`` grid) and, on top of the squares, the geometry's level
    curve ``k^-1 = kmin`` of the RDW's rule (thick); for a fixed posture also the paper's rule's level, thin and
    faint, for comparison."""
    kc, kmin = hex_color("KINV_LEVEL"), float(geometry.summary["kmin"])
    field = geometry.kinv if geometry.branch_kinv is None else geometry.branch_kinv
    rho, z = geometry.kinv_rho, geometry.kinv_z
    others = [v for v in kinv_levels if abs(v - kmin) > 1e-9 and field.max() > v]
    of = f" of the {branch}" if branch else ""
    if others:
        cs = ax.contour(rho / s, z / s, field, levels=others, colors=kc, linewidths=THIN_WIDTH, linestyles="dashdot",
                        alpha=0.8, zorder=4)
        avoid = [tuple(np.array(q.bounds) / s) for name, q in geometry.squares.items()
                 if name in ("regular", "rdw") and q.edge > 0]
        texts = ax.clabel(cs, fmt="k⁻¹=%.2f", fontsize=6, manual=_label_positions(rho, z, field, others, avoid, s))
        for t in texts:
            t.set_zorder(12)
            t.set_bbox({"facecolor": "white", "edgecolor": "none", "alpha": 0.85, "pad": 0.5})
        handles["iso-k⁻¹ " + ", ".join(f"{v:g}" for v in others) + of] = Line2D(
            [], [], color=kc, linewidth=THIN_WIDTH, linestyle="dashdot")
    other = geometry.squares.get("rdw_other")
    if branch and other is not None and other.rule == "any" and geometry.curves["kmin_other"]:
        faint = lighten("KINV_LEVEL", 0.45)
        ax.plot(*polyline(geometry.curves["kmin_other"], s), color=faint, linewidth=1.0, linestyle="dotted",
                zorder=4, gid="kmin-other")
        handles[f"k⁻¹ = {kmin:g} of the best IK solution (the paper's rule)"] = Line2D(
            [], [], color=faint, linewidth=1.0, linestyle="dotted")
    if geometry.curves["kmin"]:
        ax.plot(*polyline(geometry.curves["kmin"], s), color=kc, linewidth=LIMIT_WIDTH, linestyle=_KMIN_DASH,
                zorder=7, gid="kmin-curve")
        handles[f"k⁻¹ = k⁻¹min = {kmin:g}{of}"] = Line2D([], [], color=kc, linewidth=LIMIT_WIDTH,
                                                          linestyle=_KMIN_DASH)


#: Dash pattern of the level curve ``k^-1 = kmin`` (the singular curves are solid).
_KMIN_DASH = (0, (5, 1.5))


def centre_marks(analysis, geometry, layers) -> list[tuple[str, tuple[float, float], str, str, str]]:
    """The centres drawn for ``layers``: ``(legend text, (rho, z), colour, marker, gid)`` of M0 (Step 1, the
    analysis's), M (the regular square's centre) and M_RDW (the RDW's), the squares' from the geometry."""
    marks = []
    m0 = getattr(analysis, "m0", None)  # robot chains have none
    if "m0" in layers and m0 is not None and np.isfinite(m0[0]):
        marks.append(("M0 (Step 1)", tuple(m0), hex_color("M0"), "ring", "M0"))
    regular, rdw = geometry.squares["regular"], geometry.squares["rdw"]
    if "regular" in layers and regular.edge > 0:
        marks.append(("M: regular centre", regular.center, hex_color("REGULAR_EDGE"), "+", "M"))
    if "rdw" in layers and rdw.edge > 0:
        marks.append(("M_RDW: RDW centre", rdw.center, hex_color("RDW_EDGE"), "x", "M_RDW"))
    return marks


def centre_style(marker: str, colour: str, size: float) -> dict:
    if marker == "ring":
        return {"marker": "o", "markersize": 1.3 * size, "markerfacecolor": "none", "markeredgecolor": colour,
                "markeredgewidth": 1.8}
    return {"marker": marker, "markersize": 1.2 * size if marker == "+" else size, "color": colour,
            "markeredgewidth": 1.8}


def label_centres(ax, analysis, geometry, layers, scale: float = 1.0, fontsize: float = 7.5) -> list:
    """Name M0, M and M_RDW beside their marks without overlaps (:func:`label_marks`); call it once the axes'
    limits are set."""
    marks = [(text.split(":")[0].split(" ")[0], (p[0] / scale, p[1] / scale), colour)
             for text, p, colour, _, _ in centre_marks(analysis, geometry, layers)]
    return label_marks(ax, marks, fontsize=fontsize)


def xy(point) -> str:
    """``"(x, y)"`` to 3 decimals, without negative zeros."""
    return "({:.3f}, {:.3f})".format(*(round(float(v), 3) + 0.0 for v in point))

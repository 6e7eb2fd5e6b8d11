"""Half-section figures (the paper's Figures 4-6 and 12) and the morphology sketch of a design.

Everything section-derived is drawn from the analysis's :class:`~orthorobots.analysis.geometry.SectionGeometry`
(:func:`~orthorobots.analysis.geometry.section_geometry`, the object ``analyze --export`` writes), so that what is
drawn and what is exported cannot disagree: the regions of 0, 2 and 4 IK solutions are its polygons (vertices on the
exact change of count), the workspace boundary, the singular curves inside it, the isolated singular points and the
level curve ``k^-1 = kmin`` of the RDW's rule are its polylines, the squares are its squares, and the marks where
each square touches what limits it are its touching points, named in the legend. The iso-``k^-1`` lines and the heat
map are drawn from its ``k^-1`` grid (the heat map clipped to the regions).

Drawing order: the regions (or the ``k^-1`` heat map), the squares' fills, the iso-``k^-1`` lines, the squares'
outlines, then what limits the squares on top of them, darker and thicker: the singular curves and the level curve
``k^-1 = kmin``, and the touching points.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Patch, Rectangle

from orthorobots.analysis.geometry import section_geometry
from orthorobots.analysis.rdw import z_axis_segment
from orthorobots.exceptions import InvalidParameter
from orthorobots.figures._layers import (
    centre_marks,
    centre_style,
    draw_contacts,
    draw_kinv_field,
    kinv_layer,
    label_centres,
    lighten,
    region_layer,
    singular_layer,
    workspace_path,
    xy,
)
from orthorobots.figures.common import analysis_label, hex_color
from orthorobots.robot.kinematics import dh_chain

__all__ = ["ALL_LAYERS", "FIELDS", "draw_morphology", "draw_section", "label_centres", "plot_section",
           "section_title"]

#: Every layer :func:`draw_section` can draw.
ALL_LAYERS = ("regions", "singular", "kinv", "segment", "m0", "regular", "rdw", "limits")
#: What :func:`plot_section` draws by default (Fig. 6 and ``analyze --plot``).
DEFAULT_LAYERS = ("regions", "singular", "kinv", "m0", "regular", "rdw", "limits")
#: What :func:`plot_section` shades under the curves: the regions by number of IK solutions, or ``k^-1``.
FIELDS = ("regions", "kinv")


def _branch_text(analysis) -> str:
    """``"IK branch det J < 0"`` of a fixed-posture analysis, ``""`` otherwise."""
    branch = analysis.branch if getattr(analysis, "posture", "any") == "fixed" else None
    if not branch:
        return ""
    sign = branch.get("det_sign", 0)
    return f"IK branch det J {'>' if sign > 0 else '<'} 0" if sign else f"IK branch {branch.get('aspect')}"


def _square_patches(ax, square, s: float, face: str | None, edge: str, zorder: int, **style):
    r0, _, z0, _ = square.bounds
    if face is not None:
        ax.add_patch(Rectangle((r0 / s, z0 / s), square.edge / s, square.edge / s, facecolor=face, edgecolor="none",
                               zorder=zorder))
    outline = Rectangle((r0 / s, z0 / s), square.edge / s, square.edge / s, fill=False, edgecolor=edge, zorder=5,
                        **{"linewidth": 1.3, **style})
    ax.add_patch(outline)
    return outline


def draw_section(ax, analysis, layers=DEFAULT_LAYERS, scale: float = 1.0, kinv_levels=(0.5, 0.75),
                 geometry=None, markersize: float = 8.0, numbers: bool = True, filled: bool = True) -> dict:
    """Draw the chosen ``layers`` of ``analysis`` into ``ax``, every length divided by ``scale``, from its
    ``geometry`` (:func:`~orthorobots.analysis.geometry.section_geometry`, computed when not given).

    A fixed-posture analysis draws the level curve of its RDW's IK branch and the branch's singular curves, and
    outlines the RDW of the paper's rule (any posture) when it was computed.

    Returns the legend entries, ``{label: handle}``, in drawing order; with ``numbers`` the labels carry the
    edges, centres and points drawn.
    """
    layers = set(layers)
    unknown = layers - set(ALL_LAYERS)
    if unknown:
        raise InvalidParameter("layers", sorted(unknown), f"any of {', '.join(ALL_LAYERS)}")
    sec = analysis.section
    geometry = section_geometry(analysis) if geometry is None else geometry
    handles: dict = {}
    s = float(scale)
    branch = _branch_text(analysis)
    if "regions" in layers:
        region_layer(ax, geometry, handles, s)
    reg, rdw = geometry.squares["regular"], geometry.squares["rdw"]
    other = geometry.squares.get("rdw_other") if getattr(analysis, "posture", "any") == "fixed" else None
    if "singular" in layers:
        singular_layer(ax, geometry, handles, s, markersize, numbers, branch)
    if "kinv" in layers:
        kinv_layer(ax, geometry, handles, s, kinv_levels, branch)
    if "regular" in layers and reg.edge > 0:
        face = lighten("REGULAR", 0.62)
        _square_patches(ax, reg, s, face if filled else None, hex_color("REGULAR_EDGE"), 2)
        handles["regular square (singularity-free)" + (f", a = {reg.edge:.3f}" if numbers else "")] = Patch(
            facecolor=face if filled else "none", edgecolor=hex_color("REGULAR_EDGE"), linewidth=1.3)
    if "rdw" in layers and rdw.edge > 0:
        face = lighten("RDW", 0.4)
        _square_patches(ax, rdw, s, face if filled else None, hex_color("RDW_EDGE"), 3)
        name = f"RDW, fixed posture: {branch}" if branch else "RDW"
        handles[f"{name} (k⁻¹ > {analysis.kmin:g})" + (f", a_RDW = {rdw.edge:.3f}" if numbers else "")] = Patch(
            facecolor=face if filled else "none", edgecolor=hex_color("RDW_EDGE"), linewidth=1.3)
    if "rdw" in layers and other is not None and other.edge > 0:
        h = _square_patches(ax, other, s, None, hex_color("RDW_EDGE"), 5, linewidth=1.2, linestyle=(0, (4, 2)))
        h.set_gid("rdw-any")
        handles["RDW of the paper's rule (any posture), for comparison" + (f", a = {other.edge:.3f}" if numbers
                                                                             else "")] = h
    if "limits" in layers:
        shown = [k for k, on in (("regular", "regular" in layers), ("rdw", "rdw" in layers)) if on]
        handles.update(draw_contacts(ax, geometry, s, 0.75 * markersize, shown))
    if "segment" in layers and getattr(sec, "design", None) is not None:
        a, b = z_axis_segment(sec, analysis.singular)
        if np.isfinite(a):
            seg, = ax.plot([a / s, b / s], [0.0, 0.0], color=hex_color("MARK"), linewidth=2.2, zorder=8,
                           solid_capstyle="butt", gid="segment-AB")
            ax.plot([a / s, b / s], [0.0, 0.0], marker="|", markersize=12, markeredgewidth=2, color=hex_color("MARK"),
                    linestyle="none", zorder=8, clip_on=False)
            for name, value in (("A", a), ("B", b)):  # above the end: inside the frame even at rho_max
                ax.annotate(name, (value / s, 0.0), xytext=(0, 9), textcoords="offset points", ha="center",
                            fontsize=10, fontweight="bold", zorder=12,
                            bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.75, "pad": 0.5})
            handles["Step 1: segment AB of z = 0" + (f", ρ from {a:.3f} to {b:.3f}" if numbers else "")] = seg
    for text, point, colour, marker, gid in centre_marks(analysis, geometry, layers):
        h, = ax.plot(point[0] / s, point[1] / s, linestyle="none", clip_on=False, gid=gid, zorder=9 + (gid != "M0"),
                     **centre_style(marker, colour, markersize))
        handles[text + (f" = {xy(point)}" if numbers else "")] = h
    return handles


def _summary(analysis, layers) -> str:
    eta = f"η = a_RDW/ρmax = {analysis.eta:.3f}"
    other = getattr(analysis, "rdw_other", None)
    if getattr(analysis, "posture", "any") == "fixed":
        eta += " (fixed posture" + (f"; any posture: {other.edge / analysis.rho_max:.3f})" if other else ")")
    parts = [eta]
    if "regular" in layers or "rdw" not in layers:
        parts.append(f"a_regular/ρmax = {analysis.regular_ratio:.3f}")
    parts.append(f"ρmax = {analysis.rho_max:.3f}")
    return ", ".join(parts) + f"  (k⁻¹min = {analysis.kmin:g}, {analysis.method} method)"


def section_title(analysis, title: str | None = None, layers=DEFAULT_LAYERS) -> str:
    """Two title lines: ``title`` (default: what was analysed, e.g. ``"Type C: r2 = 1, d4 = 1.5"``, and for a fixed
    posture its IK branch), then eta, a_regular / rho_max and rho_max."""
    first = title
    if first is None:
        label = analysis_label(analysis)
        first = label[:1].upper() + label[1:]
        branch = _branch_text(analysis)
        if branch:
            first += f"; RDW for a fixed posture: one {branch}"
    return f"{first}\n{_summary(analysis, layers)}"


def plot_section(analysis, title: str | None = None, layers=DEFAULT_LAYERS, kinv_levels=(0.5, 0.75),
                 field: str = "regions", geometry=None, fill_squares: bool = True) -> Figure:
    """The half-section of an analysis (the paper's Figures 4-6): regions shaded by the number of IK solutions (or
    a ``k^-1`` heat map), singular curves, iso-``k^-1`` lines, the regular square and the RDW, the points where each
    touches what limits it, the centres marked and named.

    Parameters
    ----------
    analysis : Analysis
    title : str, optional
        First title line (default: :func:`section_title`'s); eta, a_regular / rho_max and rho_max follow on a second.
    layers : iterable of str
        Any of :data:`ALL_LAYERS`; ``"segment"`` draws the paper's Step 1 (points A, B and segment AB),
        ``"limits"`` the contacts of the squares with their limits.
    kinv_levels : sequence of float
        Iso-``k^-1`` lines drawn besides ``k^-1 = kmin``.
    field : {"regions", "kinv"}
        What is shaded under the curves: the regions by number of IK solutions, or ``k^-1`` of the RDW's rule as a
        heat map with a colour bar below the axes (the squares are then outlined, not filled).
    geometry : SectionGeometry, optional
        The analysis's geometry (:func:`~orthorobots.analysis.geometry.section_geometry`), when the caller has it.
    fill_squares : bool
        Fill the squares (else they are outlined only).

    Returns
    -------
    matplotlib.figure.Figure
        One axes, the legend outside it on the right.

    Raises
    ------
    InvalidParameter
        For a ``field`` not in :data:`FIELDS`.
    """
    if field not in FIELDS:
        raise InvalidParameter("field", field, f"one of {', '.join(FIELDS)}")
    sec = analysis.section
    fig = Figure(figsize=(8.6, 6.0 if field == "regions" else 6.9))
    ax = fig.add_subplot()
    geometry = section_geometry(analysis) if geometry is None else geometry
    drawn, heat = set(layers), None
    if field == "kinv":
        values = geometry.kinv if geometry.branch_kinv is None else geometry.branch_kinv
        heat = draw_kinv_field(ax, geometry.kinv_rho, geometry.kinv_z, values, 1.0, clip=workspace_path(geometry, 1.0))
        drawn.discard("regions")
    handles = draw_section(ax, analysis, drawn, kinv_levels=kinv_levels, geometry=geometry,
                           filled=fill_squares and heat is None)
    ax.set_aspect("equal")
    ax.set_xlim(-0.02 * sec.rho_max, sec.rho_max * 1.04)
    ax.set_ylim(sec.z[0] * 1.04, sec.z[-1] * 1.04)
    ax.set_xlabel("ρ = √(x² + y²)  (length units of the design)")
    ax.set_ylabel("z  (length units of the design)")
    ax.set_title(section_title(analysis, title, drawn), fontsize=9)
    if heat is not None:
        branch = _branch_text(analysis)
        fig.colorbar(heat, ax=ax, location="bottom", shrink=0.75, aspect=40, pad=0.11,
                     label=f"k⁻¹ = σmin / σmax of the {branch or 'best IK solution'} (white: singular or unreachable)")
    ax.legend(list(handles.values()), list(handles.keys()), loc="upper left", bbox_to_anchor=(1.02, 1.0),
              fontsize=7, frameon=False, borderaxespad=0.0)
    ax.grid(alpha=0.2)
    label_centres(ax, analysis, geometry, drawn)
    return fig


def draw_morphology(ax, design) -> None:
    """A 3D line drawing of ``design`` at the home pose into a ``projection="3d"`` axes: links, joint axes, tip."""
    path, origins, axes = dh_chain(design)
    size = max(np.ptp(path, axis=0).max(), design.d4)
    base = np.array([[0, 0, -0.35 * size], [0, 0, 0]])
    ax.plot(*base.T, color=hex_color("BASE"), linewidth=4, solid_capstyle="butt")
    ax.plot(*path.T, color=hex_color("LINK"), linewidth=2.5, marker="o", markersize=2)
    for o, a in zip(origins, axes, strict=True):
        seg = np.array([o - 0.18 * size * a, o + 0.18 * size * a])
        ax.plot(*seg.T, color=hex_color("AXIS"), linewidth=1.5)
    ax.plot(*path[-1], marker="o", color=hex_color("TIP"), markersize=5)
    lo = np.minimum(path.min(axis=0), base.min(axis=0)) - 0.2 * size
    hi = np.maximum(path.max(axis=0), base.max(axis=0)) + 0.2 * size
    mid, half = (lo + hi) / 2, (hi - lo).max() / 2
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_box_aspect((1, 1, 1), zoom=1.35)
    ax.view_init(elev=22, azim=-55)
    ax.set_axis_off()

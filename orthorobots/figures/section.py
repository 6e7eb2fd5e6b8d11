"""Half-section figures (the paper's Figures 4-6 and 12) and the morphology sketch of a design.

The regions of 0, 2 and 4 IK solutions are filled from the solution count on a fine grid computed with the closed-form
IK (:func:`orthorobots.robot.ik.section_ik`), so the fill meets the singular curves to within half a fine cell (below a
pixel at 200 dpi, under the red line). An analysis without a DH design (a robot chain) falls back to its section grid.

Drawing order: the regions (or the ``k^-1`` heat map), the squares' fills, the iso-``k^-1`` lines, the squares'
outlines, then what limits the squares on top of them, darker and thicker: the singular curves and the level curve
``k^-1 = kmin`` of the RDW's rule, and the points where each square touches its limits
(:func:`orthorobots.analysis.limits.square_limits`), named in the legend.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Patch, Rectangle

from orthorobots.analysis.limits import branch_kinv, square_limits
from orthorobots.analysis.rdw import z_axis_segment
from orthorobots.analysis.section import point_conditioning
from orthorobots.analysis.workspace import DHWorkspace
from orthorobots.exceptions import InvalidParameter
from orthorobots.figures._layers import (
    centre_marks,
    centre_style,
    draw_contacts,
    draw_kinv_field,
    isolated_singular_points,
    kinv_layer,
    label_centres,
    lighten,
    singular_layer,
    xy,
)
from orthorobots.figures.common import analysis_label, hex_color
from orthorobots.robot.ik import section_ik
from orthorobots.robot.kinematics import dh_chain

__all__ = ["ALL_LAYERS", "FIELDS", "FineSection", "draw_morphology", "draw_section", "fine_section",
           "isolated_singular_points", "label_centres", "plot_section", "section_title"]

#: Every layer :func:`draw_section` can draw.
ALL_LAYERS = ("regions", "singular", "kinv", "segment", "m0", "regular", "rdw", "limits")
#: What :func:`plot_section` draws by default (Fig. 6 and ``analyze --plot``).
DEFAULT_LAYERS = ("regions", "singular", "kinv", "m0", "regular", "rdw", "limits")
#: What :func:`plot_section` shades under the curves: the regions by number of IK solutions, or ``k^-1``.
FIELDS = ("regions", "kinv")
#: Fine-grid cells across the reach for the IK-solution count and for ``k^-1``.
COUNT_CELLS = 480
KINV_CELLS = 200


@dataclass(frozen=True)
class FineSection:
    """The half-section resampled for drawing: ``count`` on ``(rho, z)``, ``kinv`` (the largest over the IK
    solutions) and, for a fixed-posture analysis, ``branch`` (the RDW branch's) on ``(kinv_rho, kinv_z)``."""

    rho: np.ndarray
    z: np.ndarray
    count: np.ndarray
    kinv_rho: np.ndarray
    kinv_z: np.ndarray
    kinv: np.ndarray
    exact: bool
    branch: np.ndarray | None = None

    def field(self, rule: str) -> np.ndarray:
        """The ``k^-1`` of the RDW rule ``rule`` (``"any"`` or ``"fixed"``)."""
        return self.branch if rule == "fixed" and self.branch is not None else self.kinv


def _axis_grid(lo: float, hi: float, step: float) -> np.ndarray:
    n = max(int(np.ceil((hi - lo) / step)), 2)
    return np.linspace(lo, hi, n + 1)


def fine_section(analysis, count_cells: int = COUNT_CELLS, kinv_cells: int = KINV_CELLS) -> FineSection:
    """Solution count and ``k^-1`` of ``analysis`` on grids of ``count_cells`` and ``kinv_cells`` steps across the
    reach (closed-form IK and Jacobians), with a margin of a few cells outside the reach so every boundary closes.
    Without a DH design (``analysis.design`` None) the analysis' own section grid is returned. A fixed-posture
    analysis also gets the ``k^-1`` of its RDW's IK branch (:func:`orthorobots.analysis.limits.branch_kinv`)."""
    sec = analysis.section
    design = getattr(analysis, "design", None)
    branch = branch_kinv(analysis) if getattr(analysis, "posture", "any") == "fixed" else None
    if design is None:
        rr, zz = np.meshgrid(sec.rho, sec.z)
        values = None if branch is None else branch(rr.ravel(), zz.ravel()).reshape(rr.shape)
        return FineSection(sec.rho, sec.z, sec.count, sec.rho, sec.z, sec.kinv, exact=False, branch=values)
    z_lo, z_hi = float(sec.z[0]), float(sec.z[-1])

    def grid(cells):
        h = sec.rho_max / cells
        return _axis_grid(0.0, sec.rho_max + 3 * h, h), _axis_grid(z_lo - 3 * h, z_hi + 3 * h, h)

    rho, z = grid(count_cells)
    rr, zz = np.meshgrid(rho, z)
    _, _, count = section_ik(design, rr.ravel(), zz.ravel())
    krho, kz = grid(kinv_cells)
    kr, kk = np.meshgrid(krho, kz)
    unit = design.length_scale  # conditioning of the normalised design: the same k^-1 at any scale
    cond = point_conditioning(DHWorkspace(design, "closed-form").normalized(), kr.ravel() / unit, kk.ravel() / unit)
    values = None if branch is None else branch(kr.ravel(), kk.ravel()).reshape(kr.shape)
    return FineSection(rho, z, count.reshape(rr.shape), krho, kz, cond.best.reshape(kr.shape), exact=True,
                       branch=values)


def _branch_text(analysis) -> str:
    """``"IK branch det J < 0"`` of a fixed-posture analysis, ``""`` otherwise."""
    branch = analysis.branch if getattr(analysis, "posture", "any") == "fixed" else None
    if not branch:
        return ""
    sign = branch.get("det_sign", 0)
    return f"IK branch det J {'>' if sign > 0 else '<'} 0" if sign else f"IK branch {branch.get('aspect')}"


def draw_section(ax, analysis, layers=DEFAULT_LAYERS, scale: float = 1.0, kinv_levels=(0.5, 0.75),
                 fine: FineSection | None = None, markersize: float = 8.0, numbers: bool = True,
                 limits: dict | None = None, filled: bool = True) -> dict:
    """Draw the chosen ``layers`` of ``analysis`` into ``ax``, every length divided by ``scale``.

    A fixed-posture analysis draws the level curve of its RDW's IK branch and outlines the RDW of the paper's rule
    (any posture) when it was computed. ``limits`` (:func:`~orthorobots.analysis.limits.square_limits`, computed
    when the ``"limits"`` layer is asked and it is not given) places the contact marks.

    Returns the legend entries, ``{label: handle}``, in drawing order; with ``numbers`` the labels carry the
    edges, centres and points drawn.
    """
    layers = set(layers)
    unknown = layers - set(ALL_LAYERS)
    if unknown:
        raise InvalidParameter("layers", sorted(unknown), f"any of {', '.join(ALL_LAYERS)}")
    sec = analysis.section
    fine = fine_section(analysis) if fine is None else fine
    handles: dict = {}
    s = float(scale)
    rule = getattr(analysis, "posture", "any")
    branch = _branch_text(analysis)
    if "regions" in layers:
        present = set(np.unique(fine.count).tolist())
        if present <= {0, 2, 4}:
            shades = {2: hex_color("TWO_SOLUTIONS"), 4: hex_color("FOUR_SOLUTIONS")}
        else:  # joint limits (robot chains): 1 and 3 solutions occur too
            shades = dict(zip((1, 2, 3, 4), ("#efefef", hex_color("TWO_SOLUTIONS"), "#d3d3d3",
                                             hex_color("FOUR_SOLUTIONS")), strict=True))
        for n, shade in shades.items():  # each region's indicator cut at 1/2: boundaries half-way between nodes
            if n in present:
                ax.contourf(fine.rho / s, fine.z / s, (fine.count == n).astype(float), levels=[0.5, 1.5],
                            colors=[shade], zorder=0)
        for n in sorted(shades, reverse=True):
            if n in present:
                handles[f"{n} IK solution{'s' if n > 1 else ''}"] = Patch(facecolor=shades[n], edgecolor="none")
    reg, rdw = analysis.regular, analysis.rdw
    other = getattr(analysis, "rdw_other", None) if rule == "fixed" else None
    if "singular" in layers:
        singular_layer(ax, analysis, handles, s, markersize, numbers, branch)
    if "kinv" in layers:
        kinv_layer(ax, analysis, fine, handles, s, kinv_levels, branch, (reg, rdw))
    if "regular" in layers and reg.edge > 0:
        r0, _, z0, _ = reg.bounds
        if filled:
            ax.add_patch(Rectangle((r0 / s, z0 / s), reg.edge / s, reg.edge / s, facecolor=lighten("REGULAR", 0.62),
                                   edgecolor="none", zorder=2))
        patch = Rectangle((r0 / s, z0 / s), reg.edge / s, reg.edge / s, fill=False, edgecolor=hex_color("REGULAR_EDGE"),
                          linewidth=1.3, zorder=5)
        ax.add_patch(patch)
        face = lighten("REGULAR", 0.62) if filled else "none"
        handles["regular square (singularity-free)" + (f", a = {reg.edge:.3f}" if numbers else "")] = Patch(
            facecolor=face, edgecolor=hex_color("REGULAR_EDGE"), linewidth=1.3)
    if "rdw" in layers and rdw.edge > 0:
        r0, _, z0, _ = rdw.bounds
        if filled:
            ax.add_patch(Rectangle((r0 / s, z0 / s), rdw.edge / s, rdw.edge / s, facecolor=lighten("RDW", 0.4),
                                   edgecolor="none", zorder=3))
        ax.add_patch(Rectangle((r0 / s, z0 / s), rdw.edge / s, rdw.edge / s, fill=False,
                               edgecolor=hex_color("RDW_EDGE"), linewidth=1.3, zorder=5))
        name = f"RDW, fixed posture: {branch}" if branch else "RDW"
        handles[f"{name} (k⁻¹ > {analysis.kmin:g})" + (f", a_RDW = {rdw.edge:.3f}" if numbers else "")] = Patch(
            facecolor=lighten("RDW", 0.4) if filled else "none", edgecolor=hex_color("RDW_EDGE"), linewidth=1.3)
    if "rdw" in layers and other is not None and other.edge > 0:
        r0, _, z0, _ = other.bounds
        h = Rectangle((r0 / s, z0 / s), other.edge / s, other.edge / s, fill=False, edgecolor=hex_color("RDW_EDGE"),
                      linewidth=1.2, linestyle=(0, (4, 2)), zorder=5, gid="rdw-any")
        ax.add_patch(h)
        handles["RDW of the paper's rule (any posture), for comparison" + (f", a = {other.edge:.3f}" if numbers
                                                                             else "")] = h
    if "limits" in layers and (reg.edge > 0 or rdw.edge > 0):
        limits = square_limits(analysis) if limits is None else limits
        shown = [k for k, on in (("regular", "regular" in layers), ("rdw", "rdw" in layers)) if on]
        handles.update(draw_contacts(ax, {**limits, "kmin": analysis.kmin}, s, 0.75 * markersize, shown))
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
    for text, point, colour, marker, gid in centre_marks(analysis, layers):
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
                 field: str = "regions", fine: FineSection | None = None, fill_squares: bool = True) -> Figure:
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
    fine : FineSection, optional
        The resampled section (:func:`fine_section`), when the caller has it.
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
    fine = fine_section(analysis) if fine is None else fine
    drawn, heat = set(layers), None
    rule = getattr(analysis, "posture", "any")
    if field == "kinv":
        values = fine.field(rule)
        heat = draw_kinv_field(ax, fine.kinv_rho, fine.kinv_z, values, 1.0, reachable=values > 0)
        drawn.discard("regions")
    handles = draw_section(ax, analysis, drawn, kinv_levels=kinv_levels, fine=fine,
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
    label_centres(ax, analysis, drawn)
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

"""Half-section figures (the paper's Figures 4-6 and 12) and the morphology sketch of a design.

The regions of 0, 2 and 4 IK solutions are filled from the solution count on a fine grid computed with the closed-form
IK (:func:`orthorobots.robot.ik.section_ik`), so the fill meets the singular curves to within half a fine cell (below a
pixel at 200 dpi, under the red line). An analysis without a DH design (a robot chain) falls back to its section grid.
"""

from __future__ import annotations

from dataclasses import dataclass

import contourpy
import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

from orthorobots.analysis.rdw import z_axis_segment
from orthorobots.analysis.section import point_conditioning
from orthorobots.analysis.workspace import DHWorkspace
from orthorobots.exceptions import InvalidParameter
from orthorobots.figures.common import analysis_label, hex_color
from orthorobots.robot.ik import section_ik
from orthorobots.robot.kinematics import dh_chain

__all__ = ["ALL_LAYERS", "FineSection", "draw_morphology", "draw_section", "fine_section",
           "isolated_singular_points", "plot_fig12", "plot_section"]

#: Every layer :func:`draw_section` can draw.
ALL_LAYERS = ("regions", "singular", "kinv", "segment", "m0", "regular", "rdw")
#: What :func:`plot_section` draws by default (Fig. 6 and ``analyze --plot``).
DEFAULT_LAYERS = ("regions", "singular", "kinv", "m0", "regular", "rdw")
#: Fine-grid cells across the reach for the IK-solution count and for ``k^-1``.
COUNT_CELLS = 480
KINV_CELLS = 200


@dataclass(frozen=True)
class FineSection:
    """The half-section resampled for drawing: ``count`` on ``(rho, z)``, ``kinv`` on ``(kinv_rho, kinv_z)``."""

    rho: np.ndarray
    z: np.ndarray
    count: np.ndarray
    kinv_rho: np.ndarray
    kinv_z: np.ndarray
    kinv: np.ndarray
    exact: bool


def _axis_grid(lo: float, hi: float, step: float) -> np.ndarray:
    n = max(int(np.ceil((hi - lo) / step)), 2)
    return np.linspace(lo, hi, n + 1)


def fine_section(analysis, count_cells: int = COUNT_CELLS, kinv_cells: int = KINV_CELLS) -> FineSection:
    """Solution count and ``k^-1`` of ``analysis`` on grids of ``count_cells`` and ``kinv_cells`` steps across the
    reach (closed-form IK and Jacobians), with a margin of a few cells outside the reach so every boundary closes.
    Without a DH design (``analysis.design`` None) the analysis' own section grid is returned."""
    sec = analysis.section
    design = getattr(analysis, "design", None)
    if design is None:
        return FineSection(sec.rho, sec.z, sec.count, sec.rho, sec.z, sec.kinv, exact=False)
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
    return FineSection(rho, z, count.reshape(rr.shape), krho, kz, cond.best.reshape(kr.shape), exact=True)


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


def draw_section(ax, analysis, layers=DEFAULT_LAYERS, scale: float = 1.0, kinv_levels=(0.5, 0.75),
                 fine: FineSection | None = None, markersize: float = 8.0, numbers: bool = True) -> dict:
    """Draw the chosen ``layers`` of ``analysis`` into ``ax``, every length divided by ``scale``.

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
            if n in present or (numbers and n in (2, 4)):
                label = f"{n} IK solution{'s' if n > 1 else ''}" + ("" if n in present else " (none here)")
                handles[label] = Patch(facecolor=shades[n], edgecolor="none")
    reg, rdw = analysis.regular, analysis.rdw
    avoid = [tuple(np.array(q.bounds) / s) for q in (reg, rdw) if q.edge > 0 and {"regular", "rdw"} & layers]
    if "kinv" in layers:
        kc = hex_color("KINV_LEVEL")
        others = [v for v in kinv_levels if abs(v - analysis.kmin) > 1e-9 and fine.kinv.max() > v]
        if others:
            cs = ax.contour(fine.kinv_rho / s, fine.kinv_z / s, fine.kinv, levels=others, colors=kc, linewidths=0.6,
                            linestyles="dashdot", alpha=0.8, zorder=3)
            texts = ax.clabel(cs, fmt="k⁻¹=%.2f", fontsize=6,
                              manual=_label_positions(fine.kinv_rho, fine.kinv_z, fine.kinv, others, avoid, s))
            for t in texts:
                t.set_zorder(12)
                t.set_bbox({"facecolor": "white", "edgecolor": "none", "alpha": 0.85, "pad": 0.5})
            handles["iso-k⁻¹ " + ", ".join(f"{v:g}" for v in others)] = Line2D([], [], color=kc, linewidth=0.6,
                                                                               linestyle="dashdot")
        if fine.kinv.max() > analysis.kmin:
            ax.contour(fine.kinv_rho / s, fine.kinv_z / s, fine.kinv, levels=[analysis.kmin], colors=kc,
                       linewidths=1.2, linestyles="dotted", zorder=3)
            handles[f"k⁻¹ = k⁻¹min = {analysis.kmin:g}"] = Line2D([], [], color=kc, linewidth=1.2, linestyle="dotted")
    if "singular" in layers:
        sc = hex_color("SINGULAR")
        for line in analysis.singular.polylines():
            ax.plot(line[:, 0] / s, line[:, 1] / s, color=sc, linewidth=1.0, zorder=4)
        handles["singular curves"] = Line2D([], [], color=sc, linewidth=1.0)
        for p in isolated_singular_points(analysis.singular, sec.rho_max):
            h, = ax.plot(p[0] / s, p[1] / s, marker="o", markersize=markersize * 0.8, color=sc,
                         markeredgecolor="black", markeredgewidth=0.6, linestyle="none", zorder=11, clip_on=False)
            handles["isolated singular point" + (f" {_xy(p)}" if numbers else "")] = h
    if "regular" in layers and reg.edge > 0:
        r0, _, z0, _ = reg.bounds
        rc = hex_color("REGULAR")
        patch = Rectangle((r0 / s, z0 / s), reg.edge / s, reg.edge / s, fill=False, hatch="///", edgecolor=rc,
                          linewidth=1.2, zorder=5)
        ax.add_patch(patch)
        handles["regular square (hatched)" + (f", a = {reg.edge:.3f}" if numbers else "")] = patch
    if "rdw" in layers and rdw.edge > 0:
        r0, _, z0, _ = rdw.bounds
        gc = hex_color("RDW")
        patch = Rectangle((r0 / s, z0 / s), rdw.edge / s, rdw.edge / s, facecolor=gc, alpha=0.55, edgecolor=gc,
                          linewidth=1.2, zorder=6)
        ax.add_patch(patch)
        handles[f"RDW (k⁻¹ > {analysis.kmin:g})" + (f", a_RDW = {rdw.edge:.3f}" if numbers else "")] = patch
    if "segment" in layers and getattr(sec, "design", None) is not None:
        a, b = z_axis_segment(sec, analysis.singular)
        if np.isfinite(a):
            seg, = ax.plot([a / s, b / s], [0.0, 0.0], color="black", linewidth=2.2, zorder=7,
                           solid_capstyle="butt", gid="segment-AB")
            ax.plot([a / s, b / s], [0.0, 0.0], marker="|", markersize=12, markeredgewidth=2, color="black",
                    linestyle="none", zorder=7, clip_on=False)
            for name, value, ha in (("A", a, "right"), ("B", b, "left")):
                ax.annotate(name, (value / s, 0.0), xytext=(-6 if ha == "right" else 6, 6), textcoords="offset points",
                            ha=ha, fontsize=10, fontweight="bold", zorder=12)
            handles["Step 1: segment AB of z = 0" + (f", ρ from {a:.3f} to {b:.3f}" if numbers else "")] = seg
    m0 = getattr(analysis, "m0", None)  # robot chains have none
    if "m0" in layers and m0 is not None and np.isfinite(m0[0]):
        h, = ax.plot(m0[0] / s, m0[1] / s, marker="o", markersize=markersize * 1.3,
                     markerfacecolor="none", markeredgecolor=hex_color("M0"), markeredgewidth=1.8, linestyle="none",
                     zorder=8, clip_on=False, gid="M0")
        handles["M0 (Step 1)" + (f" = {_xy(m0)}" if numbers else "")] = h
    if "regular" in layers and reg.edge > 0:
        h, = ax.plot(reg.center[0] / s, reg.center[1] / s, marker="+", markersize=markersize * 1.2, color="black",
                     markeredgewidth=1.5, linestyle="none", zorder=9, clip_on=False, gid="M")
        handles["M: regular centre" + (f" {_xy(reg.center)}" if numbers else "")] = h
    if "rdw" in layers and rdw.edge > 0:
        h, = ax.plot(rdw.center[0] / s, rdw.center[1] / s, marker="x", markersize=markersize, color="#0b4d1a",
                     markeredgewidth=1.8, linestyle="none", zorder=10, clip_on=False, gid="M_RDW")
        handles["M_RDW: RDW centre" + (f" {_xy(rdw.center)}" if numbers else "")] = h
    return handles


def _xy(point) -> str:
    """``"(x, y)"`` to 3 decimals, without negative zeros."""
    return "({:.3f}, {:.3f})".format(*(round(float(v), 3) + 0.0 for v in point))


def _summary(analysis, layers) -> str:
    parts = [f"η = a_RDW/ρmax = {analysis.eta:.3f}"]
    if "regular" in layers or "rdw" not in layers:
        parts.append(f"a_regular/ρmax = {analysis.regular_ratio:.3f}")
    parts.append(f"ρmax = {analysis.rho_max:.3f}")
    return ", ".join(parts) + f"  (k⁻¹min = {analysis.kmin:g}, {analysis.method} method)"


def plot_section(analysis, title: str | None = None, layers=DEFAULT_LAYERS, kinv_levels=(0.5, 0.75)) -> Figure:
    """The half-section of an analysis (the paper's Figures 4-6): regions shaded by the number of IK solutions,
    singular curves, iso-``k^-1`` lines, the regular square hatched, the RDW square filled, the centres marked.

    Parameters
    ----------
    analysis : Analysis
    title : str, optional
        First title line (default: the design's label); eta, a_regular / rho_max and rho_max follow on a second.
    layers : iterable of str
        Any of :data:`ALL_LAYERS`; ``"segment"`` draws the paper's Step 1 (points A, B and segment AB).
    kinv_levels : sequence of float
        Iso-``k^-1`` lines drawn besides ``k^-1 = kmin``.

    Returns
    -------
    matplotlib.figure.Figure
        One axes, the legend outside it on the right.
    """
    sec = analysis.section
    fig = Figure(figsize=(8.6, 6.0))
    ax = fig.add_subplot()
    handles = draw_section(ax, analysis, layers, kinv_levels=kinv_levels)
    ax.set_aspect("equal")
    ax.set_xlim(-0.02 * sec.rho_max, sec.rho_max * 1.04)
    ax.set_ylim(sec.z[0] * 1.04, sec.z[-1] * 1.04)
    ax.set_xlabel("ρ = √(x² + y²)  (length units of the design)")
    ax.set_ylabel("z")
    ax.set_title(f"{title or analysis_label(analysis)}\n{_summary(analysis, layers)}", fontsize=9)
    ax.legend(list(handles.values()), list(handles.keys()), loc="upper left", bbox_to_anchor=(1.02, 1.0),
              fontsize=7, frameon=False, borderaxespad=0.0)
    ax.grid(alpha=0.2)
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


def plot_fig12(analyses, kinv_levels=()) -> Figure:
    """The paper's Figure 12 as one figure: for each analysis a morphology sketch (home pose) above its
    half-section, every section normalised by its ``rho_max`` so that the panels have equal size; one legend."""
    analyses = list(analyses)
    n = len(analyses)
    fig = Figure(figsize=(3.0 * n, 8.0), layout="constrained")
    grid = fig.add_gridspec(2, n, height_ratios=[0.8, 2.0])
    legend: dict = {}
    z_top = max(max(abs(a.section.z[0]), abs(a.section.z[-1])) / a.rho_max for a in analyses)
    for k, analysis in enumerate(analyses):
        label = analysis_label(analysis)
        design = getattr(analysis, "design", None)
        if design is not None:
            sketch = fig.add_subplot(grid[0, k], projection="3d")
            draw_morphology(sketch, design)
            sketch.set_title(label, fontsize=9, pad=0)
        ax = fig.add_subplot(grid[1, k])
        handles = draw_section(ax, analysis, ("regions", "singular", "kinv", "regular", "rdw"),
                               scale=analysis.rho_max, kinv_levels=kinv_levels, markersize=6, numbers=False)
        for text, h in handles.items():
            legend.setdefault(text, h)
        ax.set_aspect("equal")
        ax.set_xlim(-0.02, 1.04)
        ax.set_ylim(-z_top * 1.04, z_top * 1.04)
        ax.set_xlabel("ρ / ρmax", fontsize=8)
        if k == 0:
            ax.set_ylabel("z / ρmax", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.2)
        ax.set_title(f"η = {analysis.eta:.3f}, a_reg/ρmax = {analysis.regular_ratio:.3f}\nρmax = "
                     f"{analysis.rho_max:.3f}", fontsize=8)
    fig.legend(list(legend.values()), list(legend.keys()), loc="outside lower center", ncol=min(len(legend), 5),
               fontsize=8, frameon=False)
    fig.suptitle("Fig. 12: morphology at the home pose (θ1 = θ2 = θ3 = 0) and half-section with regular square and "
                 f"RDW (k⁻¹ > {analyses[0].kmin:g}); sections normalised by ρmax", fontsize=10)
    return fig

"""The paper's Figure 12 as one figure: each design's morphology at the home pose above its half-section."""

from __future__ import annotations

from matplotlib.figure import Figure

from orthorobots.analysis.geometry import section_geometry
from orthorobots.figures.common import analysis_label
from orthorobots.figures.section import draw_morphology, draw_section, label_centres

__all__ = ["PANEL_LAYERS", "panel_legend_key", "plot_fig12"]

#: What each section of the panel draws.
PANEL_LAYERS = ("regions", "singular", "kinv", "regular", "rdw", "limits")


def plot_fig12(analyses, kinv_levels=(), title: str | None = None, geometries=None) -> Figure:
    """For each analysis a morphology sketch (home pose) above its half-section, every section normalised by its
    ``rho_max`` so that the panels have equal size; one legend below.

    ``title`` replaces the default one (the paper's Fig. 12 caption); ``geometries`` are the analyses'
    :func:`~orthorobots.analysis.geometry.section_geometry` when the caller has them.
    """
    analyses = list(analyses)
    geometries = [section_geometry(a) for a in analyses] if geometries is None else list(geometries)
    n = len(analyses)
    fig = Figure(figsize=(3.0 * n, 8.4), layout="constrained")
    grid = fig.add_gridspec(2, n, height_ratios=[0.8, 2.0])
    legend: dict = {}
    z_top = max(max(abs(a.section.z[0]), abs(a.section.z[-1])) / a.rho_max for a in analyses)
    sections = []
    for k, (analysis, geometry) in enumerate(zip(analyses, geometries, strict=True)):
        label = analysis_label(analysis)
        design = getattr(analysis, "design", None)
        if design is not None:
            sketch = fig.add_subplot(grid[0, k], projection="3d")
            draw_morphology(sketch, design)
            sketch.set_title(label, fontsize=9, pad=0)
        ax = fig.add_subplot(grid[1, k])
        handles = draw_section(ax, analysis, PANEL_LAYERS, scale=analysis.rho_max, kinv_levels=kinv_levels,
                               geometry=geometry, markersize=6, numbers=False)
        for text, h in handles.items():
            legend.setdefault(panel_legend_key(text), h)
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
        sections.append((ax, analysis, geometry))
    fig.legend(list(legend.values()), list(legend.keys()), loc="outside lower center", ncol=min(len(legend), 4),
               fontsize=8, frameon=False)
    fig.suptitle(title or "Fig. 12: morphology at the home pose (θ1 = θ2 = θ3 = 0) and half-section with the regular "
                 f"square and the RDW (k⁻¹ > {analyses[0].kmin:g}); sections normalised by ρmax", fontsize=10)
    for ax, analysis, geometry in sections:  # once the layout is final
        label_centres(ax, analysis, geometry, PANEL_LAYERS, scale=analysis.rho_max, fontsize=6.5)
    return fig


def panel_legend_key(text: str) -> str:
    """One legend entry for the same mark in several panels: the point counts dropped."""
    return text.split(" (")[0] if text.endswith(" points)") else text

"""The figure of ``orthorobots compare``: bars of eta and a_regular / rho_max, and every half-section normalised by
its reach."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from orthorobots.figures.common import hex_color
from orthorobots.figures.fig12 import PANEL_LAYERS, panel_legend_key
from orthorobots.figures.section import draw_section

__all__ = ["plot_comparison"]


def plot_comparison(comparison) -> Figure:
    """Bars of eta and ``a_regular / rho_max`` with their values, and each item's half-section in ``rho / rho_max``
    (regions, singular curves, the level ``k^-1 = kmin``, the regular square and the RDW, where each touches its
    limits); one legend.

    The bars' legend sits above the bars, outside them, so it covers no bar and no value; each section is framed by
    its own z range (the same rho range and scale in every panel), so a flat section fills its panel's width.
    """
    rows = comparison.rows
    n = len(rows)
    fig = Figure(figsize=(max(2.3 * n, 8.0), 8.6), layout="constrained")
    grid = fig.add_gridspec(2, n, height_ratios=[1.0, 1.6])
    bars = fig.add_subplot(grid[0, :])
    x = np.arange(n)
    reg = bars.bar(x - 0.2, [r.regular_ratio for r in rows], 0.4, label="a_regular / ρmax (singularity-free square)",
                   color=hex_color("REGULAR"), alpha=0.75)
    rdw = bars.bar(x + 0.2, [r.eta for r in rows], 0.4, color=hex_color("RDW"),
                   label=f"η = a_RDW / ρmax (RDW: k⁻¹ > {comparison.kmin:g})")
    bars.bar_label(reg, fmt="%.3f", fontsize=7, padding=2)
    bars.bar_label(rdw, fmt="%.3f", fontsize=7, padding=2)
    bars.set_xticks(x, [f"{r.name}\n{r.kind.split(':')[0]}" for r in rows], fontsize=8)
    bars.set_ylabel("edge / ρmax (unitless)")
    bars.set_ylim(0, 1)
    bars.tick_params(axis="y", labelsize=8)
    bars.grid(axis="y", alpha=0.3)
    bars.legend(fontsize=8, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=2, frameon=False, borderaxespad=0.2)
    types = sum(1 for r in rows if r.kind.startswith("type"))
    robots = n - types
    what = []
    if types:
        what.append("the paper's Fig. 12 designs" if all(r.name.startswith("fig12-") for r in rows
                                                         if r.kind.startswith("type")) else "orthogonal designs")
    if robots:
        what.append("real robots' positioning chains")
    title = " and ".join(what)
    bars.set_title(title[0].upper() + title[1:] + f", normalised by reach (k⁻¹min = {comparison.kmin:g})",
                   fontsize=10, pad=22)
    legend: dict = {}
    for k, (row, result) in enumerate(zip(rows, comparison.results, strict=True)):
        ax = fig.add_subplot(grid[1, k])
        handles = draw_section(ax, result, PANEL_LAYERS, scale=result.rho_max, kinv_levels=(), markersize=5,
                               numbers=False)
        for label, h in handles.items():
            legend.setdefault(panel_legend_key(label), h)
        z_lo, z_hi = result.z_min / result.rho_max, result.z_max / result.rho_max
        margin = 0.04 * max(z_hi - z_lo, 1.0)
        ax.set_xlim(-0.02, 1.05)
        ax.set_ylim(z_lo - margin, z_hi + margin)
        ax.set_aspect("equal")
        ax.set_title(f"{row.name}\nη = {row.eta:.3f}", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_xlabel("ρ / ρmax", fontsize=8)
        if k == 0:
            ax.set_ylabel("z / ρmax", fontsize=8)
        ax.grid(alpha=0.2)
    fig.legend(list(legend.values()), list(legend.keys()), loc="outside lower center", ncol=min(len(legend), 4),
               fontsize=8, frameon=False)
    return fig

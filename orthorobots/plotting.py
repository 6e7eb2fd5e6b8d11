"""Figures (matplotlib): the half-section like the paper's Figures 4-6, and iso-eta maps like its Figures 7-11.

The only module that imports matplotlib; it uses the non-interactive Agg canvas, so it works without a display.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from .analysis import Analysis

__all__ = ["plot_comparison", "plot_map", "plot_section", "save_figure"]


def save_figure(fig: Figure, path: str | Path, dpi: int = 130) -> Path:
    """Save ``fig`` as a PNG (or any format matplotlib infers from the suffix)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    return path


def plot_section(analysis: Analysis, title: str | None = None, kinv_levels=(0.25, 0.5, 0.75)) -> Figure:
    """The half-section of an analysis: reachable region shaded by the number of IK solutions, singular curves,
    iso-``k^-1`` lines, the largest singularity-free square hatched, the RDW square filled, the centres marked."""
    sec = analysis.section
    fig = Figure(figsize=(6.4, 6.0))
    ax = fig.add_subplot()
    ax.contourf(sec.rho, sec.z, sec.count, levels=[0.5, 2.5, 4.5], colors=["#e4e4e4", "#c4c4c4"])
    ax.set_aspect("equal")
    contour = ax.contour(sec.rho, sec.z, sec.kinv, levels=list(kinv_levels), colors="tab:blue", linewidths=0.6,
                         linestyles="dotted")
    ax.clabel(contour, fmt="k⁻¹=%.2f", fontsize=6)
    for i, line in enumerate(analysis.singular.polylines()):
        ax.plot(line[:, 0], line[:, 1], color="tab:red", linewidth=1.0, label="singular curves" if i == 0 else None)
    reg, rdw = analysis.regular, analysis.rdw
    if reg.edge > 0:
        r0, _, z0, _ = reg.bounds
        ax.add_patch(Rectangle((r0, z0), reg.edge, reg.edge, fill=False, hatch="///", edgecolor="black",
                               linewidth=1.0, label=f"regular square, edge {reg.edge:.3f}"))
        ax.plot(*reg.center, marker="+", color="black", markersize=9)
    if rdw.edge > 0:
        r0, _, z0, _ = rdw.bounds
        ax.add_patch(Rectangle((r0, z0), rdw.edge, rdw.edge, facecolor="tab:blue", alpha=0.45, edgecolor="navy",
                               label=f"RDW (k⁻¹ > {analysis.kmin:g}), edge {rdw.edge:.3f}"))
        ax.plot(*rdw.center, marker="x", color="navy", markersize=8)
    if np.isfinite(analysis.m0[0]):
        ax.plot(*analysis.m0, marker="o", color="tab:orange", markersize=5, linestyle="none", label="M0 (Step 1)")
    ax.set_xlim(-0.02 * sec.rho_max, sec.rho_max * 1.05)
    ax.set_ylim(-sec.z_max * 1.05, sec.z_max * 1.05)
    ax.set_xlabel("ρ = √(x² + y²)")
    ax.set_ylabel("z")
    d = analysis.design.as_dict()
    params = ", ".join(f"{k}={v:g}" for k, v in d.items() if v)
    kind = analysis.design.type or "no type"
    summary = f"η = {analysis.eta:.3f} ({analysis.method}), ρmax = {analysis.rho_max:.3f}"
    ax.set_title(title or f"{kind}: {params}\n{summary}", fontsize=10)
    ax.legend(loc="upper right", fontsize=7, framealpha=0.85)
    ax.grid(alpha=0.2)
    return fig


def plot_map(result, best=None, levels_step: float = 0.05) -> Figure:
    """Iso-eta map of a sweep (paper Figs. 7-11): filled contours, labelled levels every ``levels_step``, the best
    grid design and, if given, the optimiser's best design marked; B1's transition d3 = d4 drawn."""
    sp = result.space
    xx, yy, eta = result.eta_map()
    fig = Figure(figsize=(6.4, 5.6))
    ax = fig.add_subplot()
    top = np.nanmax(eta) if np.isfinite(eta).any() else levels_step
    levels = np.arange(0.0, top + levels_step, levels_step)
    if np.isfinite(eta).any():
        filled = ax.contourf(xx, yy, eta, levels=levels, cmap="viridis")
        fig.colorbar(filled, ax=ax, label="η = a_RDW / ρmax")
        lines = ax.contour(xx, yy, eta, levels=levels[1:], colors="white", linewidths=0.6)
        ax.clabel(lines, fmt="%.2f", fontsize=7)
    lo, hi = result.options["range"]
    if sp.kind == "B1":
        ax.plot([lo, hi], [lo, hi], color="tab:red", linewidth=1.2, label="B1/B2 transition d3 = d4")
    point, value = result.best()
    label_grid = f"best grid design η={value:.3f} at ({point[0]:.3g}, {point[1]:.3g})"
    if sp.scale_invariant:
        ratio = point[1] / point[0]
        label_grid = f"best ratio {sp.axes[1]}/{sp.axes[0]} = {ratio:.3f}: η={value:.3f}"
        ray = np.array([lo, hi])
        ax.plot(ray, ray * ratio, color="white", linestyle="--", linewidth=1.0)
        ax.plot(*point, marker="o", color="white", markeredgecolor="black", label=label_grid)
    else:
        ax.plot(*point, marker="o", color="white", markeredgecolor="black", linestyle="none", label=label_grid)
    if best is not None:
        ax.plot(*best.point, marker="*", markersize=13, color="tab:orange", markeredgecolor="black",
                linestyle="none", label=f"optimiser: η={best.eta:.3f} at ({best.point[0]:.3g}, {best.point[1]:.3g})")
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_aspect("equal")
    ax.set_xlabel(sp.axes[0])
    ax.set_ylabel(sp.axes[1])
    fixed = ", ".join(f"{k} = {v:g}" for k, v in sp.fixed.items())
    o = result.options
    title = f"Type {sp.kind}: iso-η for k⁻¹min = {o['kmin']:g}" + (f" ({fixed})" if fixed else "")
    if sp.scale_invariant:
        title += f"\nη depends on {sp.axes[1]}/{sp.axes[0]} only: map implied by {o['grid']} ratios"
    else:
        title += f"\n{o['grid']} x {o['grid']} grid"
    ax.set_title(title, fontsize=10)
    ax.legend(loc="lower right" if sp.kind != "B1" else "upper left", fontsize=7, framealpha=0.85)
    return fig


def plot_comparison(comparison) -> Figure:
    """Bars of eta and a_regular/rho_max, and every half-section normalised by its reach (``orthorobots compare``)."""

    n = len(comparison.rows)
    fig = Figure(figsize=(max(2.2 * n, 8.0), 7.5), layout="constrained")
    grid = fig.add_gridspec(2, n, height_ratios=[1.0, 1.5])
    bars = fig.add_subplot(grid[0, :])
    x = np.arange(n)
    bars.bar(x - 0.2, [r.regular_ratio for r in comparison.rows], 0.4, label="a_regular / ρmax", color="0.6")
    bars.bar(x + 0.2, [r.eta for r in comparison.rows], 0.4, label=f"η = a_RDW / ρmax (k⁻¹ > {comparison.kmin:g})",
             color="tab:blue")
    bars.set_xticks(x, [f"{r.name}\n({r.kind.split(':')[0]})" for r in comparison.rows], fontsize=8)
    bars.set_ylim(0, 1)
    bars.legend(fontsize=8, loc="upper right")
    bars.set_title("Orthogonal types (best designs, Fig. 12) and real robots' positioning chains")
    for k, (row, result) in enumerate(zip(comparison.rows, comparison.results, strict=True)):
        ax = fig.add_subplot(grid[1, k])
        sec, scale = result.section, result.rho_max
        ax.contourf(sec.rho / scale, sec.z / scale, sec.count, levels=[0.5, 1.5, 2.5, 3.5, 4.5],
                    colors=["#eeeeee", "#dddddd", "#cfcfcf", "#bdbdbd"])
        pts = result.singular.points / scale
        ax.plot(pts[:, 0], pts[:, 1], ",", color="tab:red")
        for square, style in ((result.regular, {"fill": False, "edgecolor": "black", "hatch": "///"}),
                              (result.rdw, {"facecolor": "tab:blue", "alpha": 0.5, "edgecolor": "navy"})):
            if square.edge > 0:
                r0, _, z0, _ = square.bounds
                ax.add_patch(Rectangle((r0 / scale, z0 / scale), square.edge / scale, square.edge / scale,
                                       **style))
        ax.set_xlim(-0.02, 1.05)
        ax.set_ylim(-1.3, 1.3)
        ax.set_aspect("equal")
        ax.set_title(f"{row.name}\nη = {row.eta:.3f}", fontsize=8)
        ax.tick_params(labelsize=6)
        ax.set_xlabel("ρ / ρmax", fontsize=7)
    return fig

"""``orthorobots reproduce``: the paper's figures regenerated, and a report setting our numbers beside its claims."""

from __future__ import annotations

import time
from pathlib import Path

from orthorobots import __version__
from orthorobots._paths import check_output_folder
from orthorobots.analysis.geometry import section_geometry
from orthorobots.analysis.pipeline import analyze
from orthorobots.cluster import check_jobs
from orthorobots.engine import batched
from orthorobots.figures.common import PAPER_CLAIMS, analysis_label, design_lengths
from orthorobots.figures.plotting import plot_fig12, plot_map, plot_section, save_figure
from orthorobots.proof.certificate import certify
from orthorobots.robot.design import PRESETS
from orthorobots.robot.space import SPACES
from orthorobots.search.type_optimum import BestDesign, best_design
from orthorobots.sweep.run import SweepResult, run_sweep, sweep_options

__all__ = ["PAPER_CLAIMS", "reproduce"]

#: What a proof's status says in the report's tables.
PROOF_WORDS = {"proved": "proved", "refuted": "REFUTED", "undecided": "undecided (box budget)", "empty": "empty"}


def _fig4to6(out: Path, resolution: int) -> list[tuple[str, str]]:
    design = PRESETS["fig4-C"]
    result = analyze(design, resolution=resolution)
    paper = analyze(design, method="paper", resolution=resolution)
    of = f"of type C ({design_lengths(design)})"
    stages = [
        ("fig4-section.png", f"Fig. 4: workspace section {of}; Step 1: segment AB of z = 0 and its middle M0",
         result, ("regions", "singular", "segment", "m0")),
        ("fig5-regular.png", f"Fig. 5: the largest singularity-free square {of}", result,
         ("regions", "singular", "m0", "regular", "limits")),
        ("fig6-rdw.png", f"Fig. 6: the RDW {of} for k⁻¹min = 0.25", result,
         ("regions", "singular", "kinv", "m0", "regular", "rdw", "limits")),
        ("fig6-rdw-paper-method.png", f"Fig. 6 with the paper's Steps 1-5: the RDW {of}", paper,
         ("regions", "singular", "kinv", "m0", "regular", "rdw", "limits")),
    ]
    files = []
    for name, caption, analysis, layers in stages:
        save_figure(plot_section(analysis, title=caption, layers=layers), out / name)
        files.append((name, caption))
    return files


def _fmt_point(sp, point) -> str:
    x, y = point
    text = f"{sp.axes[0]} = {x:.3g}, {sp.axes[1]} = {y:.3g}"
    return text + f" ({sp.axes[0]}/{sp.axes[1]} = {x / y:.3f})"


@batched
def reproduce(out: str | Path, grid: int = 31, ratios: int = 61, resolution: int = 64, jobs: int = -1,
              progress: bool = True, scenes: bool = True, optimizer_iterations: int = 30) -> Path:
    """Regenerate the paper's Figures 4-12 and write ``out/report.md``.

    Parameters
    ----------
    out : path
        Output folder (created). Sweeps are kept in ``out/sweeps/`` and resumed when run again.
    grid : int
        Grid per axis for the maps of G and H.
    ratios : int
        Ratios along the ratio curve of B1, C and E.
    resolution : int
        Section resolution of every analysis.
    jobs : int
        joblib workers (-1: all cores; at most the cores).
    scenes : bool
        Also write the meshcat pages of the Fig. 12 designs.
    optimizer_iterations : int
        Generations of the differential evolution per type.

    Returns
    -------
    pathlib.Path
        The report.

    Raises
    ------
    InvalidParameter
        ``out`` or ``jobs``, before anything is computed or written.
    """
    out = check_output_folder(out, "out")
    check_jobs(jobs)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    figures = _fig4to6(out, resolution)
    rows, bests = [], {}
    for kind, sp in SPACES.items():
        options = sweep_options(kind, grid=ratios if sp.scale_invariant else grid, resolution=resolution)
        result: SweepResult = run_sweep(options, out / "sweeps" / f"{kind}.zarr", jobs=jobs, progress=progress)
        point, grid_eta = result.best()
        best: BestDesign = best_design(sp, options.analysis, options.range, x0=point, workers=1 if jobs == 1 else 2,
                                       maxiter=optimizer_iterations)
        bests[kind] = best
        paper_at_best = analyze(best.analysis.design, method="paper", resolution=resolution).eta
        claim = PAPER_CLAIMS[kind]
        name = f"fig{claim['figure']}-map-{kind}.png"
        save_figure(plot_map(result, best, claim=claim, figure=claim["figure"]), out / name)
        figures.append((name, f"Fig. {claim['figure']}: iso-η map of type {kind}"))
        rows.append((kind, claim, point, grid_eta, best, result, paper_at_best))
    fig12, geometries = [], []
    for kind in SPACES:
        preset_name = f"fig12-{kind}"
        analysis = analyze(PRESETS[preset_name], resolution=resolution)
        geometry = section_geometry(analysis)  # one geometry: the figures and the 3D page draw the same
        geometries.append(geometry)
        name = f"fig12-{kind}.png"
        label = analysis_label(analysis)
        save_figure(plot_section(analysis, title=f"Fig. 12: the RDW of {label.replace(': ', ' (', 1)})",
                                 geometry=geometry), out / name)
        page = None
        if scenes:
            from orthorobots.scene.scene import write_html

            page = f"fig12-{kind}-scene.html"
            write_html(analysis, out / page, name=preset_name, geometry=geometry)  # titled as `show` titles it
        fig12.append((preset_name, analysis, certify(analysis), name, page))
    save_figure(plot_fig12([row[1] for row in fig12], geometries=geometries), out / "fig12-panel.png")
    elapsed = time.perf_counter() - started
    report = out / "report.md"
    report.write_text(_report(figures, rows, fig12, elapsed, resolution), encoding="utf-8")
    return report


def _proof(cert) -> str:
    """``"proved"`` when both squares are, else each square's status: what the interval-arithmetic proof said."""
    if cert.status == "proved":
        return "proved"
    return " / ".join(f"{name}: {PROOF_WORDS.get(info['status'], info['status'])}"
                      for name, info in cert.squares.items())


#: What a "proved" in the report's tables means, said once.
PROOF_NOTE = ("Each square is proved by interval arithmetic (orthorobots.proof: a box covering of the joint torus, "
              "built from the Pinocchio model of the design's URDF, sharing no code with the square search): "
              "\"proved\" means that no singular configuration maps into the regular square and that every point "
              "of the RDW has an IK solution with k⁻¹ > k⁻¹min; \"undecided\" means the box budget ran out before "
              "the proof closed (nothing is claimed); \"REFUTED\" comes with a witness point.")


def _report(figures, rows, fig12, elapsed: float, resolution: int) -> str:
    lines = [
        "# orthorobots: reproduction of Zein, Wenger & Chablat, RDW of 3R orthogonal manipulators",
        "",
        f"Generated by `orthorobots reproduce` (orthorobots {__version__}) in {elapsed:.0f} s; k⁻¹min = 0.25, "
        f"global method, section resolution {resolution}. A point's k⁻¹ is the largest over its IK solutions.",
        "",
        "## Best η per type: the paper's claims and ours",
        "",
        "The paper reads its best values off iso-η contour levels drawn every 0.05, so its figures are lower bounds "
        "to within one level. Ours: the best grid point of the sweep, then scipy's differential evolution (seeded) "
        "over the same range, and the optimum's squares proved. " + PROOF_NOTE,
        "",
        "| type | paper: best η | paper: where | ours: best grid η | ours: optimiser η | ours: where (optimiser) "
        "| proof of the optimum's squares | paper's Steps 1-5 at our optimum | ours − paper |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for kind, claim, _point, grid_eta, best, result, paper_eta in rows:
        sp = result.space
        lines.append(
            f"| {kind} | {claim['eta']:.2f} | {claim['where']} | {grid_eta:.3f} | {best.eta:.3f} | "
            f"{_fmt_point(sp, best.point)} | {_proof(best.certificate)} | {paper_eta:.3f} | "
            f"{best.eta - claim['eta']:+.3f} |")
    lines += ["", "## The designs of Fig. 12", "",
              "The paper gives these designs (its Fig. 12 caption) as ones of the highest η of each type, read off its "
              "iso-η maps (Figs. 7-11); it states no η per design, so its column is the type's best η.", "",
              "| design | type | paper: lengths | paper: η (best of the type) | ours: η (global) | ours − paper "
              "| a_RDW | RDW centre (ρ, z) | a_regular / ρmax | ρmax | proof |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, analysis, cert, _, _ in fig12:
        c = analysis.rdw.center
        claim = PAPER_CLAIMS[analysis.design.type]
        lines.append(f"| {name} | {analysis.design.type} | {design_lengths(analysis.design)} | {claim['eta']:.2f} | "
                     f"{analysis.eta:.3f} | {analysis.eta - claim['eta']:+.3f} | {analysis.rdw.edge:.3f} | "
                     f"({c[0]:.3f}, {c[1]:.3f}) | {analysis.regular_ratio:.3f} | {analysis.rho_max:.3f} | "
                     f"{_proof(cert)} |")
    lines += ["", "## Differences from the paper", ""]
    for kind, claim, _point, _grid_eta, best, result, _ in rows:
        sp = result.space
        note = f"- Type {kind}: best η {best.eta:.3f} against the paper's {claim['eta']:.2f}"
        if claim["ratio"] is not None:
            ratio = best.point[1] / best.point[0]
            note += (f"; best at {sp.axes[1]}/{sp.axes[0]} = {ratio:.3f} against the paper's "
                     f"{claim['ratio']:.3f} ({claim['where']})")
        lo, hi = result.options.range
        on_edge = any(abs(v - hi) <= 5e-3 * (hi - lo) for v in best.point) and not sp.scale_invariant
        if on_edge:
            note += f" (at the edge of the swept range {lo:g}-{hi:g}: η still grows towards larger lengths)"
        if not sp.scale_invariant and (lo, hi) != (0.25, 5.0):
            note += (f"; its map spans {lo:g}-{hi:g}, beyond the paper's designs (lengths up to 4)"
                     + ("" if on_edge else ", and the optimum lies inside"))
        lines.append(note + ".")
    lines += [
        "- Type G has no optimum at finite lengths: as d3 and d4 grow against r3 = 1 it tends to type B1, whose best "
        "η G approaches from below; its range stops at 10.",
        "- For types G and H the four IK solutions of a point do not share one k⁻¹ (the paper says they do); the "
        "largest over the solutions is used, as the paper's general rule says.",
        "- The paper's Steps 1-5 grow the RDW in steps of the scan and only test scan points: the squares they "
        "return can hold points with k⁻¹ slightly below k⁻¹min (see the README); the global method's squares are "
        "proved.",
        "",
        "## Figures",
        "",
    ]
    for name, caption in figures:
        lines += [f"### {caption}", "", f"![{caption}]({name})", ""]
    lines += ["### Fig. 12: morphology, workspace and RDW of the paper's design of each type", "",
              "One panel, every section normalised by its ρmax (equal-sized panels):", "",
              "![Fig. 12 panel](fig12-panel.png)", "", "Each design on its own scale:", ""]
    for name, _analysis, _, png, page in fig12:
        lines += [f"![{name}]({png})", ""]
        if page:
            lines += [f"3D scene (meshcat, offline page): [{page}]({page})", ""]
    return "\n".join(lines) + "\n"

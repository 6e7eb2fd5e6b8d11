import re
from pathlib import Path

import numpy as np
import pytest

from orthorobots.analysis.pipeline import analyze
from orthorobots.analysis.report import analysis_label
from orthorobots.reproduce import PAPER_CLAIMS, reproduce
from orthorobots.robot.design import PRESETS
from orthorobots.sweep.store import DONE, SweepFile


@pytest.mark.slow
def test_reproduce_writes_every_figure_and_the_report(tmp_path, monkeypatch):
    import orthorobots.reproduce as module

    drawn = {}
    real_save = module.save_figure

    def recording_save(fig, path):
        drawn[Path(path).name] = fig
        return real_save(fig, path)

    monkeypatch.setattr(module, "save_figure", recording_save)
    report = reproduce(tmp_path, grid=4, ratios=4, resolution=24, jobs=1, progress=False, scenes=True,
                       optimizer_iterations=2)
    text = report.read_text()
    for kind, claim in PAPER_CLAIMS.items():
        name = f"fig{claim['figure']}-map-{kind}.png"
        assert (tmp_path / name).stat().st_size > 10_000 and f"]({name})" in text
        assert (tmp_path / f"fig12-{kind}.png").exists() and (tmp_path / f"fig12-{kind}-scene.html").exists()
        # the 3D page is titled as `show --preset fig12-{kind}` titles it, and its figure names the same design
        page = (tmp_path / f"fig12-{kind}-scene.html").read_text(encoding="utf-8")
        label = analysis_label(analyze(PRESETS[f"fig12-{kind}"], resolution=24))
        assert f"<title>orthorobots — fig12-{kind} ({label})</title>" in page
        assert drawn[f"fig12-{kind}.png"].axes[0].get_title().startswith(
            f"Fig. 12: the RDW of {label.replace(': ', ' (', 1)})")
        # the report's best grid eta is the sweep file's
        data = SweepFile.load(tmp_path / "sweeps" / f"{kind}.zarr")
        grid_eta = float(np.max(np.where(data.status == DONE, data.eta, -np.inf)))
        assert f"| {kind} | {claim['eta']:.2f} | {claim['where']} | {grid_eta:.3f} |" in text
        # each map names the paper's claim, our best grid design and the optimiser's, and draws eta = 0 apart
        names = [t.get_text() for legend in drawn[name].legends for t in legend.get_texts()]
        assert any(n.startswith(f"paper: best η ≈ {claim['eta']:.2f}") for n in names), names
        assert any(n.startswith("best grid") for n in names) and any(n.startswith("optimiser") for n in names)
    # the Fig. 12 rows are the analyses of the presets, printed to the same digits, beside the paper's values
    from orthorobots.figures.common import design_lengths
    from orthorobots.proof.certificate import certify

    for kind, claim in PAPER_CLAIMS.items():
        a = analyze(PRESETS[f"fig12-{kind}"], resolution=24)
        c = a.rdw.center
        proof = certify(a)
        word = "proved" if proof.passed else proof.squares["rdw"]["status"]
        row = (f"| fig12-{kind} | {kind} | {design_lengths(a.design)} | {claim['eta']:.2f} | {a.eta:.3f} | "
               f"{a.eta - claim['eta']:+.3f} | {a.rdw.edge:.3f} | ({c[0]:.3f}, {c[1]:.3f}) | {a.regular_ratio:.3f} | "
               f"{a.rho_max:.3f} | ")
        assert row in text and word in text.split(row)[1].split("\n")[0]
    # the report says what ran: the interval-arithmetic proof, not a sampled check called a certificate
    assert "interval arithmetic" in text and "certified independently" not in text and "| pass |" not in text
    # every figure is titled the same way: "Fig. N: ..."
    for name, fig in drawn.items():
        title = fig._suptitle.get_text() if fig._suptitle is not None else fig.axes[0].get_title()
        assert title.startswith("Fig. "), (name, title)
        assert re.search(r"\b[dr][234]=", title) is None, (name, title)  # lengths spaced "d3 = 4" everywhere
    for name in ("fig4-section.png", "fig5-regular.png", "fig6-rdw.png", "fig6-rdw-paper-method.png",
                 "fig12-panel.png"):
        assert (tmp_path / name).stat().st_size > 10_000
        assert f"]({name})" in text
    fig4 = analyze(PRESETS["fig4-C"], resolution=24)

    def legend(name):
        return [t.get_text() for t in drawn[name].axes[0].get_legend().get_texts()]

    assert any(n.startswith("Step 1: segment AB of z = 0, ρ from 0.500 to 2.500") for n in legend("fig4-section.png"))
    assert not any(n.startswith("RDW") for n in legend("fig4-section.png"))
    regular = f"regular square (singularity-free), a = {fig4.regular.edge:.3f}"
    assert any(n.startswith(regular) for n in legend("fig5-regular.png"))
    assert any(n.startswith(f"RDW (k⁻¹ > 0.25), a_RDW = {fig4.rdw.edge:.3f}") for n in legend("fig6-rdw.png"))
    for name in ("fig5-regular.png", "fig6-rdw.png"):
        assert f"η = a_RDW/ρmax = {fig4.eta:.3f}" in drawn[name].axes[0].get_title()
    panel = drawn["fig12-panel.png"]
    assert sum(ax.name == "3d" for ax in panel.axes) == 5 and len(panel.axes) == 10
    assert "## Differences from the paper" in text
    # a second run resumes the sweeps instead of recomputing them: their files are not rewritten
    def stamps():  # every file of the sweep stores (zarr folders)
        return {p: p.stat().st_mtime_ns for p in (tmp_path / "sweeps").glob("*.zarr/**/*") if p.is_file()}

    before = stamps()
    assert len({p.relative_to(tmp_path / "sweeps").parts[0] for p in before}) == 5
    reproduce(tmp_path, grid=4, ratios=4, resolution=24, jobs=1, progress=False, scenes=False,
              optimizer_iterations=2)
    assert stamps() == before

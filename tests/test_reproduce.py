import pytest

from orthorobots.reproduce import PAPER_CLAIMS, reproduce


@pytest.mark.slow
def test_reproduce_writes_every_figure_and_the_report(tmp_path):
    report = reproduce(tmp_path, grid=4, ratios=4, resolution=24, jobs=1, progress=False, scenes=True,
                       optimizer_iterations=2)
    text = report.read_text()
    for kind, claim in PAPER_CLAIMS.items():
        assert (tmp_path / f"fig{claim['figure']}-map-{kind}.png").exists()
        assert (tmp_path / f"fig12-{kind}.png").exists() and (tmp_path / f"fig12-{kind}-scene.html").exists()
        assert f"| {kind} | {claim['eta']:.2f} |" in text
    for name in ("fig4-section.png", "fig5-regular.png", "fig6-rdw.png", "fig6-rdw-paper-method.png"):
        assert (tmp_path / name).stat().st_size > 10_000
        assert f"]({name})" in text
    assert "## Differences from the paper" in text
    # a second run resumes the sweeps instead of recomputing them: their files are not rewritten
    def stamps():  # every file of the sweep stores (zarr folders)
        return {p: p.stat().st_mtime_ns for p in (tmp_path / "sweeps").glob("*.zarr/**/*") if p.is_file()}

    before = stamps()
    assert len({p.relative_to(tmp_path / "sweeps").parts[0] for p in before}) == 5
    reproduce(tmp_path, grid=4, ratios=4, resolution=24, jobs=1, progress=False, scenes=False,
              optimizer_iterations=2)
    assert stamps() == before

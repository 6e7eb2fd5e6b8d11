"""The figures: what they draw (legend entries, artists, colours) and the files they write."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from matplotlib.colors import to_rgb
from PIL import Image
from scipy.spatial import cKDTree

from orthorobots import InvalidParameter, colors, preset
from orthorobots.analysis.pipeline import analyze
from orthorobots.analysis.rdw import z_axis_segment
from orthorobots.cli import build_parser
from orthorobots.figures.map import ETA_LEVELS, map_field
from orthorobots.figures.plotting import (
    FIGURE_SUFFIXES,
    plot_comparison,
    plot_fig12,
    plot_map,
    plot_section,
    save_figure,
)
from orthorobots.figures.section import COUNT_CELLS, isolated_singular_points
from orthorobots.robot.kinematics import dh_chain, tip_position
from orthorobots.search.compare import compare
from orthorobots.sweep.run import run_sweep, sweep_options

MAGIC = {".png": b"\x89PNG\r\n\x1a\n", ".pdf": b"%PDF-"}


@pytest.fixture(scope="module")
def fig4():
    return analyze(preset("fig4-C"), resolution=32, backend="closed-form")


@pytest.fixture(scope="module")
def fig12e():
    return analyze(preset("fig12-E"), resolution=32, backend="closed-form")


def labels(ax_or_fig) -> list[str]:
    """The texts of the legend of an axes, or of the legends of a figure."""
    legends = getattr(ax_or_fig, "legends", None) or [ax_or_fig.get_legend()]
    return [t.get_text() for legend in legends for t in legend.get_texts()]


def handle(ax, start: str):
    legend = ax.get_legend()
    for h, t in zip(legend.legend_handles, legend.get_texts(), strict=True):
        if t.get_text().startswith(start):
            return h
    raise AssertionError(f"no legend entry starting with {start!r}: {labels(ax)}")


# -- output ---------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("suffix", FIGURE_SUFFIXES)
def test_every_suffix_writes_a_real_file_of_its_format(fig4, tmp_path, suffix):
    path = save_figure(plot_section(fig4), tmp_path / f"sub/fig{suffix}")
    assert path == tmp_path / f"sub/fig{suffix}"
    head = path.read_bytes()[:400]
    if suffix == ".svg":
        assert b"<svg" in head
    else:
        assert head.startswith(MAGIC[suffix])
    if suffix == ".png":
        with Image.open(path) as image:
            dpi = image.info["dpi"]
        assert dpi == pytest.approx((200, 200), abs=0.1)


@pytest.mark.parametrize("name", ["noext", "fig.jpg", "fig.png.txt"])
def test_a_bad_suffix_is_refused_naming_the_path_and_nothing_is_written(fig4, tmp_path, name):
    with pytest.raises(InvalidParameter, match=r"path=.*ending in \.png, \.svg, \.pdf$") as info:
        save_figure(plot_section(fig4), tmp_path / name)
    assert info.value.name == "path"
    assert list(tmp_path.iterdir()) == []


def test_cli_plot_prints_the_path_written_and_refuses_a_bad_suffix(tmp_path):
    out = tmp_path / "c.svg"
    cli = [sys.executable, "-m", "orthorobots", "analyze", "--preset", "fig4-C", "--resolution", "24",
           "--backend", "closed-form", "--plot"]
    ok = subprocess.run([*cli, str(out)], capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    assert ok.stderr.strip() == f"wrote {out}" and b"<svg" in out.read_bytes()[:400]
    bad = subprocess.run([*cli, str(tmp_path / "noext")], capture_output=True, text=True)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert "--plot" in bad.stderr and ".png, .svg, .pdf" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.svg"]


def test_help_has_no_markup_and_every_command_a_description_and_an_example():
    parser = build_parser()
    text = parser.format_help()
    assert "``" not in text and "any unit" in text
    commands = parser._subparsers._group_actions[0].choices
    for name, sub in commands.items():
        page = sub.format_help()
        assert sub.description and "``" not in page, name
        assert f"example:\n  orthorobots {name} " in page, name
    sweep = commands["sweep"].format_help()
    assert "counts ratios" in sweep and "r3 = 1 is fixed" in sweep


# -- sections -------------------------------------------------------------------------------------------------------
def test_section_legend_names_every_artist_and_uses_the_shared_colours(fig4):
    fig = plot_section(fig4)
    ax = fig.axes[0]
    names = labels(ax)
    for start in ("4 IK solutions", "2 IK solutions", "k⁻¹ = k⁻¹min = 0.25", "singular curves", "regular square",
                  "RDW (k⁻¹ > 0.25)", "M0 (Step 1)", "M: regular centre", "M_RDW: RDW centre"):
        assert any(n.startswith(start) for n in names), (start, names)
    assert to_rgb(handle(ax, "RDW").get_facecolor()) == pytest.approx(colors.RDW, abs=1 / 255)
    assert to_rgb(handle(ax, "singular curves").get_color()) == pytest.approx(colors.SINGULAR, abs=1 / 255)
    assert to_rgb(handle(ax, "4 IK").get_facecolor()) == pytest.approx(colors.FOUR_SOLUTIONS, abs=1 / 255)
    assert handle(ax, "k⁻¹ = k⁻¹min").get_linestyle() == ":"
    assert f"η = a_RDW/ρmax = {fig4.eta:.3f}" in ax.get_title()
    # the legend sits outside the axes (right of them), so it covers nothing
    fig.canvas.draw()
    assert ax.get_legend().get_window_extent().x0 >= ax.get_window_extent().x1
    # M0 is a hollow ring drawn below the RDW centre, which stays visible
    m0, m_rdw = (next(line for line in ax.lines if line.get_gid() == gid) for gid in ("M0", "M_RDW"))
    assert m0.get_markerfacecolor() == "none" and m0.get_zorder() < m_rdw.get_zorder()


def test_unknown_layers_are_refused_with_the_allowed_ones(fig4):
    with pytest.raises(InvalidParameter, match=r"layers=\['grid'\] is not allowed: any of regions, singular, kinv, "
                                               r"segment, m0, regular, rdw"):
        plot_section(fig4, layers=("regions", "grid"))


def test_fill_meets_the_singular_curves_without_a_halo(fig4):
    ax = plot_section(fig4, layers=("regions",)).axes[0]
    assert len(ax.collections) == 1  # one region: 4 solutions
    fill = ax.collections[0]
    vertices = np.concatenate([p.vertices for p in fill.get_paths() if len(p.vertices)])
    far_from_axis = vertices[:, 0] > 1e-9
    distance, _ = cKDTree(fig4.singular.points).query(vertices[far_from_axis])
    cell = fig4.rho_max / COUNT_CELLS
    assert distance.max() <= 0.5 * cell + fig4.singular.spacing  # half a fine cell (under a pixel at 200 dpi)
    # and it does fill the workspace: M0 and the RDW centre are inside
    assert any(p.contains_point(fig4.m0) for p in fill.get_paths())


def test_kinv_labels_sit_above_the_hatching(fig12e):
    ax = plot_section(fig12e).axes[0]
    texts = [t for t in ax.texts if t.get_text().startswith("k⁻¹=")]
    assert texts, "no iso-k^-1 label"
    hatch = max(p.get_zorder() for p in ax.patches)
    assert all(t.get_zorder() > hatch and t.get_bbox_patch() is not None for t in texts)


def test_fig4_shows_step_1_segment_ab(fig4):
    ax = plot_section(fig4, layers=("regions", "singular", "segment", "m0")).axes[0]
    a, b = z_axis_segment(fig4.section, fig4.singular)
    assert (a, b) == pytest.approx((0.5, 2.5), abs=1e-3)
    assert any(n.startswith("Step 1: segment AB of z = 0") for n in labels(ax))
    segment = next(line for line in ax.lines if line.get_gid() == "segment-AB")
    assert list(segment.get_xdata()) == pytest.approx([a, b]) and list(segment.get_ydata()) == [0.0, 0.0]
    assert {"A", "B"} <= {t.get_text() for t in ax.texts}
    assert not any(n.startswith("RDW") or n.startswith("regular") for n in labels(ax))


def test_eta_is_in_the_title_even_without_the_rdw_layer(fig4):
    ax = plot_section(fig4, title="Fig. 5", layers=("regions", "singular", "regular")).axes[0]
    assert ax.get_title().startswith("Fig. 5\n") and f"{fig4.eta:.3f}" in ax.get_title()


def test_fig12_e_marks_its_isolated_singular_point(fig12e, fig4):
    point = isolated_singular_points(fig12e.singular, fig12e.rho_max)
    np.testing.assert_allclose(point, [[4 * np.sqrt(2), 0.0]], atol=1e-9)
    assert len(isolated_singular_points(fig4.singular, fig4.rho_max)) == 0  # its line images lie on the curves
    ax = plot_section(fig12e).axes[0]
    marker = handle(ax, "isolated singular point (5.657, 0.000)")
    assert marker.get_marker() == "o"
    # it limits the regular square: the square's right edge passes through it (within the stated tolerance)
    assert fig12e.regular.bounds[1] == pytest.approx(4 * np.sqrt(2), abs=2 * fig12e.tolerance + 1e-3)


def test_fig12_panel_has_equal_sections_and_a_sketch_per_design():
    analyses = [analyze(preset(f"fig12-{k}"), resolution=24, backend="closed-form") for k in "B1 C E G H".split()]
    fig = plot_fig12(analyses)
    fig.canvas.draw()
    sketches = [ax for ax in fig.axes if ax.name == "3d"]
    sections = [ax for ax in fig.axes if ax.name != "3d"]
    assert len(sketches) == 5 and len(sections) == 5
    sizes = np.array([(ax.get_window_extent().width, ax.get_window_extent().height) for ax in sections])
    np.testing.assert_allclose(sizes, np.broadcast_to(sizes[0], sizes.shape), rtol=0.01)
    assert all(ax.get_xlim() == sections[0].get_xlim() and ax.get_ylim() == sections[0].get_ylim()
               for ax in sections)
    names = labels(fig)
    for start in ("4 IK solutions", "singular curves", "k⁻¹ = k⁻¹min", "regular square", "RDW", "M: regular centre",
                  "M_RDW", "isolated singular point"):
        assert any(n.startswith(start) for n in names), (start, names)
    assert "2 IK solutions" not in " ".join(names)  # none of these designs has a 2-solution region


@pytest.mark.parametrize("name", ["fig12-B1", "fig12-E", "fig12-G", "fig12-H"])
def test_morphology_sketch_is_the_dh_chain_at_home(name):
    design = preset(name)
    path, _, axes = dh_chain(design)
    np.testing.assert_allclose(path[-1], tip_position(design, np.zeros(3)), atol=1e-12)
    np.testing.assert_allclose(axes[0], [0, 0, 1], atol=1e-12)
    # orthogonal manipulator: adjacent joint axes are orthogonal (alpha2 = -90°, alpha3 = +90°)
    np.testing.assert_allclose([axes[0] @ axes[1], axes[1] @ axes[2]], [0.0, 0.0], atol=1e-12)
    assert len(path) == 8


# -- maps -----------------------------------------------------------------------------------------------------------
def fake_eta(design, options):
    """A smooth fake eta: 0 (no RDW) for small d4, largest at the corner (5, 5) for G and H."""
    x = design.d3 + design.r2 + design.d2
    y = design.d4
    if y < 1.0:
        return 0.0, 0.0, (np.nan, np.nan)
    return 0.1 + 0.05 * (x + y) / 2 - 0.02 * abs(x - y), 0.7, (1.0, 0.0)


def failing(design, options):
    raise ValueError("boom")


def fake_sweep(kind, grid, evaluate=fake_eta):
    return run_sweep(sweep_options(kind, grid=grid), None, jobs=1, progress=False, evaluate=evaluate)


def test_map_one_colour_scale_no_rdw_colour_paper_claim_and_unclipped_markers():
    result = fake_sweep("G", 5)
    fig = plot_map(result)
    ax = fig.axes[0]
    filled = ax.collections[0]
    np.testing.assert_allclose(filled.levels, ETA_LEVELS)
    assert filled.norm.vmin == 0.0 and filled.norm.vmax == pytest.approx(0.6)
    names = labels(fig)
    assert "η = 0: no RDW" in names
    no_rdw = fig.legends[0].legend_handles[names.index("η = 0: no RDW")]
    assert to_rgb(no_rdw.get_facecolor()) == pytest.approx(colors.NO_RDW, abs=1 / 255)
    assert any(n.startswith("paper: best η ≈ 0.50 at d3 ≈ 1.5 d4") for n in names)
    best = [n for n in names if n.startswith("best grid design")]
    assert best and "on the range edge" in best[0]  # the fake optimum is the corner (5, 5)
    markers = [line for line in ax.lines if line.get_marker() == "o"]
    assert markers and not any(m.get_clip_on() for m in markers)
    assert "pchip" in ax.get_title()


def test_map_keeps_the_computed_values_at_the_grid_nodes():
    result = fake_sweep("H", 5)
    _, _, eta, no_rdw, missing = map_field(result, cells=301)  # nodes every 75 cells
    data = result.data
    for (x, y), value in zip(data.points, data.eta, strict=True):
        j, i = (np.rint((np.array([x, y]) - 0.25) / (4.75 / 300))).astype(int)
        if value > 0:
            assert eta[i, j] == pytest.approx(value, abs=1e-12) and no_rdw[i, j] < 0.5
        else:
            assert no_rdw[i, j] > 0.5
    assert not (missing > 0.5).any()


def test_b1_map_fills_the_whole_b1_half_and_labels_b2():
    result = fake_sweep("B1", 6)
    xx, yy, eta, _, _ = map_field(result)
    b1 = xx > yy
    assert np.isfinite(eta[b1]).all() and np.isnan(eta[~b1 & (yy > xx)]).all()
    ax = plot_map(result).axes[0]
    assert any("B2" in t.get_text() for t in ax.texts)
    assert "B1/B2 transition d3 = d4" in labels(ax.figure)


@pytest.mark.parametrize("kind", ["G", "C"])
def test_two_point_and_all_failed_maps_do_not_crash(tmp_path, kind):
    save_figure(plot_map(fake_sweep(kind, 2)), tmp_path / "two.png")
    failed = fake_sweep(kind, 3, evaluate=failing)
    fig = plot_map(failed)
    assert any("no computed point" in t.get_text() for t in fig.axes[0].texts)
    save_figure(fig, tmp_path / "failed.png")
    assert (tmp_path / "two.png").stat().st_size > 1000 and (tmp_path / "failed.png").stat().st_size > 1000


# -- compare --------------------------------------------------------------------------------------------------------
def test_comparison_figure_labels_values_and_title():
    comparison = compare(["fig12-C", "fig12-H"], resolution=24)
    fig = plot_comparison(comparison)
    bars = fig.axes[0]
    assert bars.get_ylabel() and "best" not in bars.get_title().lower()
    assert bars.get_title().startswith("The paper's Fig. 12 designs")
    texts = {t.get_text() for t in bars.texts}
    for row in comparison.rows:
        assert f"{row.eta:.3f}" in texts and f"{row.regular_ratio:.3f}" in texts
    assert len(bars.get_legend().get_texts()) == 2
    names = labels(fig)
    assert any(n.startswith("RDW") for n in names) and "singular curves" in names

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
    for start in ("4 IK solutions", "k⁻¹ = k⁻¹min = 0.25", "workspace boundary", "regular square",
                  "RDW (k⁻¹ > 0.25)", "M0 (Step 1)", "M: regular centre", "M_RDW: RDW centre",
                  "regular square touches the workspace boundary", "RDW touches k⁻¹ = 0.25"):
        assert any(n.startswith(start) for n in names), (start, names)
    assert not any("none here" in n or n.startswith("2 IK") for n in names)  # fig4 has no 2-solution region
    assert to_rgb(handle(ax, "RDW").get_edgecolor()) == pytest.approx(colors.RDW_EDGE, abs=1 / 255)
    assert to_rgb(handle(ax, "workspace boundary").get_color()) == pytest.approx(colors.SINGULAR, abs=1 / 255)
    assert to_rgb(handle(ax, "k⁻¹ = k⁻¹min").get_color()) == pytest.approx(colors.KINV_LEVEL, abs=1 / 255)
    assert to_rgb(handle(ax, "4 IK").get_facecolor()) == pytest.approx(colors.FOUR_SOLUTIONS, abs=1 / 255)
    assert f"η = a_RDW/ρmax = {fig4.eta:.3f}" in ax.get_title()
    assert "length units" in ax.get_ylabel() and "length units" in ax.get_xlabel()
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
    """The regions are the geometry's polygons, whose vertices are bisected onto the exact change of count: they
    lie on the singular curves to 1/32 of a grid step (under a pixel at 200 dpi)."""
    from orthorobots.analysis.geometry import section_geometry

    ax = plot_section(fig4, layers=("regions",)).axes[0]
    (fill,) = [p for p in ax.patches if (p.get_gid() or "").startswith("region-")]  # one region: 4 solutions
    vertices = fill.get_path().vertices
    far_from_axis = vertices[:, 0] > 1e-9
    distance, _ = cKDTree(fig4.singular.points).query(vertices[far_from_axis])
    assert distance.max() <= fig4.section.spacing / 32 + fig4.singular.spacing
    np.testing.assert_allclose(vertices, np.concatenate(section_geometry(fig4).regions[4][0]))
    # and it does fill the workspace: M0 and the RDW centre are inside
    assert fill.get_path().contains_point(fig4.m0) and fill.get_path().contains_point(fig4.rdw.center)


def test_kinv_labels_sit_above_the_squares(fig12e):
    ax = plot_section(fig12e).axes[0]
    texts = [t for t in ax.texts if t.get_text().startswith("k⁻¹=")]
    assert texts, "no iso-k^-1 label"
    squares = max(p.get_zorder() for p in ax.patches)
    assert all(t.get_zorder() > squares and t.get_bbox_patch() is not None for t in texts)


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
    from orthorobots.analysis.geometry import section_geometry

    np.testing.assert_allclose(section_geometry(fig12e).isolated, [[4 * np.sqrt(2), 0.0]], atol=1e-9)
    assert len(section_geometry(fig4).isolated) == 0  # its line images lie on the curves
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
    for start in ("4 IK solutions", "workspace boundary", "k⁻¹ = k⁻¹min", "regular square", "RDW", "M: regular centre",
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


def _artists_by_gid(ax, prefix):
    return [a for a in [*ax.lines, *ax.patches] if (a.get_gid() or "").startswith(prefix)]


def _line_vertices(ax, gid) -> np.ndarray:
    """Vertices of the line ``gid`` (polylines joined by NaN breaks)."""
    (line,) = [line for line in ax.lines if line.get_gid() == gid]
    xy = np.column_stack([line.get_xdata(), line.get_ydata()])
    return xy[np.isfinite(xy[:, 0])]


def test_limiting_curves_are_drawn_on_top_and_every_contact_is_marked_and_named(fig12e):
    """fig12-E: the RDW is limited by an inward dent of k^-1 = kmin, the regular square by the boundary and the
    isolated singular point; the limiting curves lie above the squares' fills, thicker than the iso-lines, and the
    marks are the touching points of the section geometry."""
    from orthorobots.analysis.geometry import section_geometry
    from orthorobots.figures._layers import LIMIT_WIDTH, THIN_WIDTH

    ax = plot_section(fig12e).axes[0]
    fills = [p for p in ax.patches if p.get_fill() and p.get_facecolor()[3] > 0 and
             not (p.get_gid() or "").startswith("region-")]
    top_fill = max(p.get_zorder() for p in fills)
    (level,) = [line for line in ax.lines if line.get_gid() == "kmin-curve"]
    assert level.get_zorder() > top_fill and level.get_linewidth() == pytest.approx(LIMIT_WIDTH)
    singular = [line for line in ax.lines if line.get_color() == colors.to_hex(colors.SINGULAR) and
                line.get_linestyle() == "-"]
    assert singular and all(line.get_zorder() > top_fill for line in singular)
    assert LIMIT_WIDTH > 2 * THIN_WIDTH and all(line.get_linewidth() > THIN_WIDTH for line in singular)
    geometry = section_geometry(fig12e)
    names = labels(ax)
    for square, kind, text in (("regular", "boundary", "regular square touches the workspace boundary"),
                               ("regular", "isolated", "regular square touches an isolated singular point"),
                               ("rdw", "kmin", "RDW touches k⁻¹ = 0.25")):
        assert any(n.startswith(text) for n in names), (text, names)
        mark, = _artists_by_gid(ax, f"contact-{square}-{kind}")
        drawn = np.column_stack([mark.get_xdata(), mark.get_ydata()])
        expected = np.array([t.point for t in geometry.squares[square].limits if t.kind == kind])
        np.testing.assert_allclose(drawn, expected)
        assert mark.get_zorder() > top_fill
    # the drawn level curve passes through the RDW's touching points (they lie on its segments)
    curve = _line_vertices(ax, "kmin-curve")
    for t in geometry.squares["rdw"].limits:
        assert np.abs(curve - t.point).max(axis=1).min() < 2 * fig12e.section.spacing
    assert not any(p.get_hatch() for p in ax.patches)  # no hatching through the fills


def test_fixed_posture_figure_draws_its_branch_and_names_it(tmp_path):
    """analyze --r2 2.5 --r3 1 --d4 1.8 --posture fixed --plot: the title names the posture and the branch, the
    drawn thick level curve is the branch's (the RDW touches it), the any-posture RDW is outlined."""
    from orthorobots.analysis.geometry import section_geometry
    from orthorobots.analysis.pipeline import AnalysisOptions
    from orthorobots.analysis.posture import branch_score
    from orthorobots.analysis.workspace import DHWorkspace
    from orthorobots.robot.design import Design

    a = analyze(Design(r2=2.5, r3=1, d4=1.8), options=AnalysisOptions(posture="fixed", both_postures=True,
                                                                      backend="closed-form"))
    sign = "<" if a.branch["det_sign"] < 0 else ">"
    ax = plot_section(a).axes[0]
    title = ax.get_title()
    assert "fixed posture" in title and f"IK branch det J {sign} 0" in title
    names = labels(ax)
    assert any(n.startswith(f"RDW, fixed posture: IK branch det J {sign} 0") for n in names), names
    assert any(n.startswith(f"k⁻¹ = k⁻¹min = 0.25 of the IK branch det J {sign} 0") for n in names)
    assert any(n.startswith("RDW touches k⁻¹ = 0.25 of its IK branch") for n in names)
    assert any(n.startswith(f"workspace boundary (singular, det J = 0), of the IK branch det J {sign} 0")
               for n in names)
    outline, = _artists_by_gid(ax, "rdw-any")
    np.testing.assert_allclose(outline.get_xy(), a.rdw_other.bounds[::2])
    assert outline.get_width() == pytest.approx(a.rdw_other.edge)
    curve = _line_vertices(ax, "kmin-curve")
    unit = a.design.length_scale
    branch = branch_score(DHWorkspace(a.design, "closed-form").normalized(), a.aspects, a.branch["aspect"])
    np.testing.assert_allclose(branch(curve[:, 0] / unit, curve[:, 1] / unit), a.kmin, atol=1e-3)  # the branch's
    for t in section_geometry(a).squares["rdw"].limits:
        assert np.abs(curve - t.point).max(axis=1).min() < 2 * a.section.spacing
    cli = [sys.executable, "-m", "orthorobots", "analyze", "--r2", "2.5", "--r3", "1", "--d4", "1.8", "--posture",
           "fixed", "--resolution", "32", "--backend", "closed-form", "--field", "kinv", "--plot",
           str(tmp_path / "h.png")]
    assert subprocess.run(cli, capture_output=True, text=True).returncode == 0
    assert (tmp_path / "h.png").stat().st_size > 10_000


def test_kinv_heat_map_with_a_colour_bar_below(fig4):
    fig = plot_section(fig4, field="kinv")
    ax, bar = fig.axes
    fig.canvas.draw()
    assert bar.get_window_extent().y1 < ax.get_window_extent().y0  # under the section
    assert "k⁻¹" in bar.get_xlabel()
    from matplotlib.collections import QuadMesh

    mesh = next(c for c in ax.collections if isinstance(c, QuadMesh))
    assert mesh.norm.vmin == 0 and mesh.norm.vmax == 1 and mesh.get_zorder() < min(p.get_zorder() for p in ax.patches)
    assert not any("IK solution" in n for n in labels(ax))  # the heat map replaces the regions
    assert all(not p.get_fill() for p in ax.patches if p.get_gid() != "task")  # squares outlined: the map shows
    with pytest.raises(InvalidParameter, match="field") as info:
        plot_section(fig4, field="manipulability")
    assert info.value.name == "field"


def _text_box(ax, text):
    return next(t for t in ax.texts if t.get_text() == text).get_window_extent()


def test_centre_labels_do_not_overlap_and_b_stays_inside_the_frame(fig12e, fig4):
    """fig12-E's M0 and M_RDW nearly coincide; fig4's B is at rho_max, on the frame's margin."""
    ax = plot_section(fig12e).axes[0]
    ax.figure.canvas.draw()
    boxes = [_text_box(ax, t) for t in ("M0", "M", "M_RDW")]
    for i in range(3):
        for j in range(i + 1, 3):
            assert not boxes[i].overlaps(boxes[j]), (i, j)
    ax = plot_section(fig4, layers=("regions", "singular", "segment", "m0")).axes[0]
    ax.figure.canvas.draw()
    frame = ax.get_window_extent()
    for name in ("A", "B"):
        box = _text_box(ax, name)
        assert frame.x0 < box.x0 and box.x1 < frame.x1, name


def test_titles_name_lengths_the_same_way():
    from orthorobots.figures.common import analysis_label

    a = analyze(preset("fig12-G"), resolution=24, backend="closed-form")
    assert analysis_label(a) == "type G: d3 = 4, r3 = 1, d4 = 2.5"
    assert plot_section(a).axes[0].get_title().startswith("Type G: d3 = 4, r3 = 1, d4 = 2.5\n")


def test_task_figure_shades_the_criterion_region_and_explains_every_mark():
    from matplotlib.contour import ContourSet

    from orthorobots.figures._layers import lighten
    from orthorobots.figures.task import task_figure
    from orthorobots.search.task import Task, design_for_task

    task = Task(rho=(1.0, 1.6), z=(-0.3, 0.3))
    result = design_for_task(task, kmin=0.25, selector="C", seed=0, certify=False, generations=2, popsize=4)
    best = result.best
    ax = task_figure(result).axes[0]
    rect = next(p for p in ax.patches if p.get_gid() == "task")
    assert to_rgb(rect.get_edgecolor()) == pytest.approx(colors.TASK, abs=1 / 255)  # the palette's amber
    names = labels(ax)
    where = "inside" if best.inside_rdw_square else "not inside"
    assert any(n.startswith("RDW") and n.endswith(f"(outline; the task is {where} it)") for n in names), names
    assert any(n.startswith("dextrous region of the task criterion: k⁻¹ > 0.255") for n in names)
    assert any(n.startswith("task ρ 1:1.6, z -0.3:0.3: inside the dextrous region") for n in names)
    squares = [p for p in ax.patches if not (p.get_gid() or "").startswith("region-")]
    assert squares and not any(p.get_fill() for p in squares)  # the RDW square is outlined, not filled
    # the shaded region is the criterion's: it holds the task rectangle (a sampled check passed on it)
    shade = next(c for c in ax.collections if isinstance(c, ContourSet) and c.filled and
                 to_rgb(c.get_facecolor()[0]) == pytest.approx(to_rgb(lighten("KINV_LEVEL", 0.78)), abs=1 / 255))
    inset = [(1.0 + 1e-3, -0.3 + 1e-3), (1.6 - 1e-3, 0.3 - 1e-3), (1.3, 0.0)]
    assert all(any(path.contains_point(p) for path in shade.get_paths()) for p in inset)
    # every mark drawn is named: the lines with a marker and the patches all have a legend entry of their style
    marked = [line for line in ax.lines if line.get_marker() not in ("None", "", None) and line.get_gid()]
    assert {line.get_gid() for line in marked} <= {"M_RDW"} and any(n.startswith("M_RDW") for n in names)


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
    assert "linear between computed values" in ax.get_title() and "half-way" in ax.get_title()  # a fake sweep


def test_map_keeps_the_computed_values_at_the_grid_nodes():
    result = fake_sweep("H", 5)
    lo, hi = result.options.range
    _, _, eta, no_rdw, missing = map_field(result, cells=301)  # nodes every 75 cells
    data = result.data
    for (x, y), value in zip(data.points, data.eta, strict=True):
        j, i = (np.rint((np.array([x, y]) - lo) / ((hi - lo) / 300))).astype(int)
        if value > 0:
            assert eta[i, j] == pytest.approx(value, abs=1e-12) and no_rdw[i, j] < 0.5
        else:
            assert no_rdw[i, j] > 0.5
    assert not (missing > 0.5).any()


def test_b1_map_fills_the_whole_b1_half_and_labels_b2():
    result = fake_sweep("B1", 6)
    xx, yy, eta, no_rdw, _ = map_field(result)
    b1 = xx > yy
    assert (np.isfinite(eta[b1]) | (no_rdw[b1] > 0.5)).all() and np.isnan(eta[~b1 & (yy > xx)]).all()
    assert not (np.isfinite(eta) & (no_rdw > 0.5)).any()
    ax = plot_map(result).axes[0]
    assert any("B2" in t.get_text() for t in ax.texts)
    assert "B1/B2 transition d3 = d4" in labels(ax.figure)


@pytest.fixture(scope="module")
def real_g():
    """A small G sweep with the default evaluation: its map bisects the eta = 0 edge and searches the crests."""
    return run_sweep(sweep_options("G", grid=7, resolution=24), None, jobs=1, progress=False)


def test_map_eta_zero_edge_is_bisected_on_the_exact_criterion(real_g):
    from orthorobots.figures._mapfield import grid_field, peak_kinv

    sp, kmin = real_g.space, real_g.options.kmin
    field = grid_field(real_g)
    assert field.exact
    edge = field.kind == "boundary"
    assert edge.sum() >= 4 and np.all(field.eta[edge] == 0)
    lo, _ = real_g.options.range
    for x, y in zip(field.x[edge], field.y[edge], strict=True):
        assert abs(peak_kinv(sp.design(x, y)) - kmin) < 1e-5  # on the level peak k^-1 = kmin
        on_line = np.isclose((np.array([x, y]) - lo) / field.step % 1, 0, atol=1e-9) | \
            np.isclose((np.array([x, y]) - lo) / field.step % 1, 1, atol=1e-9)
        assert on_line.any()  # on a grid line, between a node with an RDW and one without
    # the criterion agrees with the analysis at every computed node: eta > 0 only where peak k^-1 > kmin
    data = real_g.data
    for (x, y), eta in zip(data.points, data.eta, strict=True):
        if eta > 0:
            assert peak_kinv(sp.design(x, y)) > kmin
    # the drawn region with an RDW reaches every one of those points (they are corners of its triangles)
    tri, _ = field.triangulation()
    drawn = np.unique(tri.triangles[~tri.mask])
    assert set(np.flatnonzero(edge)) <= set(drawn.tolist())
    _, _, eta, no_rdw, _ = map_field(real_g, cells=121)
    assert np.isfinite(eta).any() and (no_rdw > 0.5).any()


def test_map_crests_are_computed_values_between_the_nodes(real_g):
    from orthorobots.figures._mapfield import grid_field
    from orthorobots.sweep.run import evaluate_design

    field = grid_field(real_g)
    crest = np.flatnonzero(field.kind == "crest")
    assert len(crest)
    node = field.kind == "node"
    for k in crest:
        x, y = field.x[k], field.y[k]
        assert field.eta[k] == pytest.approx(evaluate_design(real_g.space.design(x, y), real_g.options)[0], abs=1e-12)
        row = node & np.isclose(field.y, y)
        assert field.eta[k] > field.eta[row].max() - 1e-12  # above the nodes of its row: the crest between them
    ridge = field.kind == "ridge"
    assert not ridge.any() or (field.eta[ridge] > 0).all()


def test_b1_eta_zero_edge_is_one_straight_ray_at_the_bisected_angle():
    from orthorobots.figures._mapfield import peak_kinv, ratio_field

    result = run_sweep(sweep_options("B1", grid=8, resolution=24), None, jobs=1, progress=False)
    field = ratio_field(result)
    assert field.exact and len(field.boundary) == 1
    (a,) = field.boundary
    hi = result.options.range[1]
    assert abs(peak_kinv(result.space.design(hi * np.cos(a), hi * np.sin(a))) - 0.25) < 1e-5
    assert field.zero_spans() == [(field.span[0], pytest.approx(a))]  # one wedge: no sawtooth
    ax = plot_map(result).axes[0]
    grey = [p for p in ax.patches if to_rgb(p.get_facecolor()) == pytest.approx(colors.NO_RDW, abs=1 / 255)]
    assert len(grey) == 1


def test_g_and_h_ranges_hold_what_the_module_says():
    """H's optimum (about r2 = 5.9, d4 = 6.3) is inside its default range and beats the old edge optimum and the
    new edge; G grows towards type B1 (no optimum at finite lengths), up to its range's edge."""
    from orthorobots.robot.design import Design
    from orthorobots.robot.space import SPACES

    def eta(**lengths):
        return analyze(Design(**lengths), resolution=48, backend="closed-form").eta

    lo, hi = SPACES["H"].default_range
    assert lo < 5.9 < hi and lo < 6.3 < hi
    best = eta(r2=5.9, r3=1, d4=6.3)
    assert best > eta(r2=4.88, r3=1, d4=5.0) and best > eta(r2=hi, r3=1, d4=hi)
    assert SPACES["G"].default_range == (0.25, 10.0)
    assert eta(d3=4, r3=1, d4=2.52) < eta(d3=10, r3=1, d4=6.3) < eta(d3=40, r3=1, d4=25.2)
    assert sweep_options("H").range == (lo, hi) and sweep_options("C").range == (0.25, 5.0)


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
    assert any(n.startswith("RDW") for n in names) and any(n.startswith("workspace boundary") for n in names)
    # the bars' legend covers no bar and no value
    fig.canvas.draw()
    legend = bars.get_legend().get_window_extent()
    for artist in [*bars.patches, *bars.texts]:
        assert not legend.overlaps(artist.get_window_extent()), artist
    # each section fills its panel: C and H are half as high as wide, their frame follows their z range
    for ax, result in zip(fig.axes[1:], comparison.results, strict=True):
        z0, z1 = ax.get_ylim()
        height = (result.z_max - result.z_min) / result.rho_max
        assert height <= z1 - z0 <= 1.1 * height


# -- palette --------------------------------------------------------------------------------------------------------
CVD = ("deuteranomaly", "protanomaly", "tritanomaly")  # colorspacious's names; severity 100 is the full -anopia


def test_every_pair_that_must_be_told_apart_reads_under_colour_vision_deficiencies():
    """Simulated deuteranopia, protanopia and tritanopia (Machado et al. 2009, colorspacious): every pair of
    :data:`colors.DISTINCT` stays more than :data:`colors.MIN_DISTANCE` apart in CAM02-UCS (about 15 times a just
    noticeable difference), and with normal vision."""
    from colorspacious import cspace_convert, deltaE

    def seen(rgb, cvd):
        if cvd is None:
            return np.asarray(rgb, dtype=float)
        return np.clip(cspace_convert(rgb, {"name": "sRGB1+CVD", "cvd_type": cvd, "severity": 100}, "sRGB1"), 0, 1)

    assert colors.MIN_DISTANCE >= 15
    worst = []
    for cvd in (None, *CVD):
        for a, b in colors.DISTINCT:
            d = float(deltaE(seen(getattr(colors, a), cvd), seen(getattr(colors, b), cvd), input_space="sRGB1",
                             uniform_space="CAM02-UCS"))
            worst.append((d, a, b, cvd))
    assert min(worst)[0] > colors.MIN_DISTANCE, sorted(worst)[:3]
    # one meaning per colour: no two named colours of different meanings are the same colour
    marks = ("M0", "TIP")  # marks, as MARK
    assert all(getattr(colors, n) == colors.MARK for n in marks)
    names = [n for n in colors.__all__ if n.isupper() and n not in ("DISTINCT", "MIN_DISTANCE", *marks)]
    values = [colors.to_hex(getattr(colors, n)) for n in names]
    assert len(set(values)) == len(values), sorted(zip(values, names, strict=True))


def test_the_robot_materials_are_the_palette_colours():
    from orthorobots.robot.urdf import LINK_COLORS

    for role, rgba in LINK_COLORS.items():
        assert rgba[:3] == pytest.approx(getattr(colors, role.upper())) and rgba[3] == 1.0

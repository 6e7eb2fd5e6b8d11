import json
from pathlib import Path

import numpy as np
import pytest

from orthorobots import InvalidParameter, preset
from orthorobots.search.compare import DEFAULT_ITEMS, TYPE_PRESETS, compare

#: The comparison fixture analyses four designs and two robot chains (about 20 s): the whole module is slow.
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def comparison():
    return compare(resolution=48)


def test_default_items_are_the_types_and_two_robots(comparison):
    names = [row.name for row in comparison.rows]
    assert names == list(DEFAULT_ITEMS) and set(TYPE_PRESETS) <= set(names) and {"ur5", "panda"} <= set(names)
    for row in comparison.rows:
        assert 0 < row.eta <= row.regular_ratio < 1, row
    kinds = {row.name: row.kind for row in comparison.rows}
    assert kinds["fig12-C"] == "type C" and kinds["ur5"].startswith("robot")


@pytest.mark.parametrize("name", TYPE_PRESETS)
def test_type_rows_agree_with_the_independent_reference(comparison, name):
    """The rows against the brute-force reference (tests/reference_crosscheck.json, no shared code), and each row
    is the comparison's own analysis of that preset."""
    reference = json.loads((Path(__file__).with_name("reference_crosscheck.json")).read_text())["designs"][name]
    k = list(DEFAULT_ITEMS).index(name)
    row, result = comparison.rows[k], comparison.results[k]
    assert result.design == preset(name) and result.resolution == 48
    assert row.rho_max == pytest.approx(reference["rho_max"], rel=1e-9)
    assert reference["eta"] - 0.003 <= row.eta <= reference["eta"] + reference["eta_err"]
    assert row.regular_ratio <= (reference["regular_edge"] + reference["regular_edge_err"]) / reference["rho_max"]


def test_table_and_figure(comparison, tmp_path):
    table = comparison.table_markdown().splitlines()
    assert table[0].startswith("| name | type / robot | rho_max | a_regular / rho_max | eta")
    assert len(table) == 2 + len(comparison.rows)
    assert "| ur5 |" in comparison.table_markdown()
    json.dumps(comparison.to_dict())
    from orthorobots.figures.common import save_figure
    from orthorobots.figures.compare import plot_comparison

    path = save_figure(plot_comparison(comparison), tmp_path / "compare.png")
    from matplotlib.image import imread

    image = imread(path)
    assert image.shape[0] > 300 and image.shape[1] > 600 and np.ptp(image) > 0


def test_labels_objects_and_errors():
    c = compare([("my C", preset("fig4-C"))], resolution=32)
    assert c.rows[0].name == "my C" and c.rows[0].kind == "type C"
    with pytest.raises(InvalidParameter):
        compare(["no-such-thing"])
    with pytest.raises(InvalidParameter):
        compare([])

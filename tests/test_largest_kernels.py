"""The fused compiled kernels of the global squares (orthorobots/analysis/_largest_kernels.py) against the numpy
reference: exactly the same squares and obstacle sets."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from orthorobots.analysis.rdw import _blocked, _largest, kinv_level_curve, rdw_global, regular_global
from orthorobots.analysis.section import half_section
from orthorobots.analysis.squares import Obstacles
from orthorobots.analysis.workspace import DHWorkspace
from orthorobots.robot.design import PRESETS

from .test_engine import RANDOM, both


def _same_obstacles(a: Obstacles, b: Obstacles) -> None:
    assert a.wall == b.wall
    assert np.array_equal(a.xs, b.xs) and np.array_equal(a.zs, b.zs)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), rows=st.integers(3, 40), cols=st.integers(3, 40),
       density=st.floats(0.0, 1.0), points=st.integers(0, 400), wall=st.booleans())
def test_largest_kernel_is_the_reference(seed, rows, cols, density, points, wall):
    """Random free masks and obstacle sets: the fused kernel returns the reference's square, bit for bit (an empty
    mask or no improving candidate: the reference's EMPTY)."""
    rng = np.random.default_rng(seed)
    h = 1.0 / (cols - 1)
    rho, z = np.linspace(0.0, 1.0, cols), (np.arange(rows) - rows // 2) * h

    class Grid:  # the fields of a HalfSection that _largest reads
        spacing = h

    Grid.rho, Grid.z = rho, z
    mask = rng.uniform(size=(rows, cols)) < density
    fine = Obstacles(rng.uniform((0.0, z[0]), (1.0, z[-1]), (points, 2)), wall=wall)
    coarse = Obstacles(fine.points[::3], wall=wall)
    gap, tol = 3 * h / 8, 1e-4
    reference, compiled = both(_largest, mask, Grid, coarse, fine, gap, tol)
    assert repr(reference) == repr(compiled)


@pytest.mark.parametrize("design", [PRESETS["fig12-E"], PRESETS["fig4-C"], *RANDOM[:3]], ids=str)
def test_global_squares_and_level_obstacles_are_the_reference(design, monkeypatch):
    """On analyses' own sections: the regular square, the RDW, and the RDW's coarse and fine obstacle sets (the
    one-call assembly of the compiled engine) equal the reference's."""
    workspace = DHWorkspace(design.__class__(**{k: v / design.length_scale for k, v in design.as_dict().items()}))
    section = half_section(workspace, 64)
    singular = workspace.singular_curves(min(5e-4 * section.rho_max, section.spacing / 4))
    tol = 1e-4 * section.rho_max
    for function, args in ((regular_global, (tol,)), (rdw_global, (0.25, tol))):
        reference, compiled = both(function, section, singular, *args)
        assert repr(reference) == repr(compiled) and reference.edge > 0
    seen = []
    monkeypatch.setattr("orthorobots.analysis.rdw._largest", lambda mask, sec, coarse, fine, gap, tol:
                        seen.append((coarse, fine)))
    both(rdw_global, section, singular, 0.25, tol)
    (ref_coarse, ref_fine), (new_coarse, new_fine) = seen
    _same_obstacles(ref_coarse, new_coarse)
    _same_obstacles(ref_fine, new_fine)
    assert len(kinv_level_curve(section, 0.25)) and len(new_fine.xs) > len(singular.rho)
    assert len(new_coarse.xs) > len(_blocked(section, singular)[1])

import numpy as np
import pytest
from hypothesis import assume, given, settings
from scipy.ndimage import maximum_filter, minimum_filter

from orthorobots import PRESETS, Design, make_kinematics
from orthorobots.analysis.section import half_section
from orthorobots.analysis.workspace import DHWorkspace
from orthorobots.robot.ik import inverse_kinematics, section_ik
from orthorobots.robot.kinematics import tip_position

from .conftest import designs


@settings(max_examples=80)
@given(designs())
def test_every_solution_reaches_the_point_and_the_original_is_found(design):
    """FK(IK(p)) = p for every solution (Pinocchio's FK), and the configuration that made p is among them."""
    assume(not design.always_singular)  # d2 = d3 = r2 = 0: a continuum of solutions, see test below
    rng = np.random.default_rng(11)
    q = rng.uniform(-np.pi, np.pi, (200, 3))
    points = tip_position(design, q)
    sols, count = inverse_kinematics(design, points)
    assert set(np.unique(count)) <= {1, 2, 3, 4}
    kin = make_kinematics(design, "pinocchio")
    valid = np.isfinite(sols[..., 0])
    reached = kin.positions(sols[valid])
    np.testing.assert_allclose(reached, np.repeat(points, count, axis=0), atol=1e-9 * max(design.length_scale, 1))
    wrapped = np.angle(np.exp(1j * (sols - q[:, None, :])))
    closest = np.nanmin(np.abs(wrapped).max(axis=-1), axis=1)
    # Points on a singular curve have merged solutions: those may be found with lower accuracy.
    assert np.mean(closest < 1e-6) > 0.98


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_well_connected_presets_have_four_solutions_everywhere(name):
    design = PRESETS[name]
    rng = np.random.default_rng(12)
    q = rng.uniform(-np.pi, np.pi, (2000, 3))
    _, count = inverse_kinematics(design, tip_position(design, q))
    assert np.mean(count == 4) > 0.999


def test_fig4_section_is_the_lune():
    """Type C, r2 = 1, d4 = 1.5: inside the circle (1, 0; 1.5), outside the circle (-1, 0; 1.5)."""
    design = PRESETS["fig4-C"]
    rng = np.random.default_rng(13)
    rho, z = rng.uniform(0, 2.6, 4000), rng.uniform(-1.6, 1.6, 4000)
    inside = (np.hypot(rho - 1, z) < 1.5) & (np.hypot(rho + 1, z) > 1.5)
    margin = np.minimum(np.abs(np.hypot(rho - 1, z) - 1.5), np.abs(np.hypot(rho + 1, z) - 1.5)) > 1e-6
    _, _, count = section_ik(design, rho, z)
    assert np.array_equal((count > 0)[margin], inside[margin])
    assert set(np.unique(count[margin])) == {0, 4}


def test_solution_counts_agree_with_forward_sampling():
    """Counts on the section grid against the images of a dense joint grid (a forward route)."""
    design = Design(d2=1, d3=2, r2=1, d4=1.5)  # cuspidal: has 2- and 4-solution regions
    sec = half_section(DHWorkspace(design, "closed-form"), 48)
    t = np.linspace(-np.pi, np.pi, 800)
    t2, t3 = np.meshgrid(t, t)
    p = tip_position(design, np.stack([np.zeros_like(t2), t2, t3], axis=-1).reshape(-1, 3))
    rho, z = np.hypot(p[:, 0], p[:, 1]), p[:, 2]
    col = np.rint(rho / sec.spacing).astype(int)
    row = np.rint((z - sec.z[0]) / sec.spacing).astype(int)
    hit = np.zeros(sec.count.shape, bool)
    hit[row, col] = True
    reachable = sec.count > 0
    disagree = reachable != hit
    near_boundary = maximum_filter(reachable, size=3) != minimum_filter(reachable, size=3)
    assert disagree.mean() < 0.06
    assert not (disagree & ~near_boundary).any()  # only cells cut by the boundary may disagree
    assert {0, 2, 4} <= set(np.unique(sec.count))


def test_unreachable_point_has_no_solution():
    q, n = inverse_kinematics(PRESETS["fig12-C"], [[100.0, 0.0, 0.0]])
    assert n[0] == 0 and np.isnan(q).all()


def test_always_singular_design_is_reported_not_solved():
    design = Design(r3=0.5, d4=1.0)
    assert design.always_singular
    _, count = inverse_kinematics(design, tip_position(design, np.array([[0.1, 0.2, 0.3]])))
    assert count[0] == 0  # a continuum of solutions: no finite list to return


@settings(max_examples=40)
@given(designs())
def test_fused_conditioning_equals_the_jacobians_route(design):
    """section_conditioning (IK and k^-1 from the closed-form Gram entries, no Jacobian built) against section_ik and
    k^-1 of the built Jacobians, closed form and Pinocchio: same solutions, k^-1 within 1e-10."""
    from orthorobots.robot.conditioning import inverse_condition
    from orthorobots.robot.ik import section_conditioning

    assume(not design.always_singular)
    rng = np.random.default_rng(14)
    ws = DHWorkspace(design, "closed-form")
    rho_max, z_min, z_max = ws.reach()
    rho, z = rng.uniform(0, rho_max, 1500), rng.uniform(z_min, z_max, 1500)
    t2, t3, kinv, count = section_conditioning(design, rho, z)
    s2, s3, scount = section_ik(design, rho, z)
    assert np.array_equal(count, scount)
    np.testing.assert_array_equal(np.isfinite(t2), np.isfinite(s2))
    np.testing.assert_allclose(t2, s2, atol=1e-12, equal_nan=True)
    np.testing.assert_allclose(t3, s3, atol=1e-12, equal_nan=True)
    valid = np.isfinite(t2)
    for backend in ("closed-form", "pinocchio"):
        jac = DHWorkspace(design, backend).jacobians(t2[valid], t3[valid])
        np.testing.assert_allclose(kinv[valid], inverse_condition(jac), rtol=0, atol=1e-10)

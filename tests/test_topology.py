import json

import numpy as np
import pytest
from hypothesis import given, settings

from orthorobots import Design, InvalidParameter, preset
from orthorobots.analysis.topology import classify
from orthorobots.robot.kinematics import det_jacobian, planar_position

from .conftest import designs, type_design

CUSPIDAL = Design(d2=1.0, d3=2.0, r2=1.0, r3=0.0, d4=1.5)


@pytest.fixture(scope="module")
def cuspidal():
    return classify(CUSPIDAL)


@pytest.mark.parametrize("kind", ["B1", "C", "E", "G", "H"])
def test_the_five_types_are_not_cuspidal_and_fully_4_solution(kind):
    rng = np.random.default_rng({"B1": 1, "C": 2, "E": 3, "G": 4, "H": 5}[kind])
    for _ in range(5):
        design = type_design(kind, rng)
        topo = classify(design, resolution=64)
        assert design.type == kind
        assert not topo.cuspidal, (design, topo.cusps)
        assert len(topo.nodes) == 0, (design, topo.nodes)
        assert topo.fully_4_solution, (design, topo.regions)
        assert topo.regions["4"]["components"] == 1
        assert topo.t_connected and topo.well_connected, (design, topo.to_dict())


def _quartic(design: Design, rho: float, z: float, t3: float):
    """F = R^2 - 4 d2^2 (u^2 + r3^2 - z^2) and its first three derivatives in theta3, and a coefficient scale.

    The elimination of theta2 written out from the geometry (ik.py's module notes), independent of its code.
    """
    d2, d3, r2, r3, d4 = design.as_tuple()
    c, s = np.cos(t3), np.sin(t3)
    k0 = rho * rho + z * z - d2 * d2 - r2 * r2 - r3 * r3 - d3 * d3 - d4 * d4
    r = [k0 - 2 * d4 * (d3 * c + r2 * s), -2 * d4 * (-d3 * s + r2 * c), -2 * d4 * (-d3 * c - r2 * s),
         -2 * d4 * (d3 * s - r2 * c)]
    u = [d3 + d4 * c, -d4 * s, -d4 * c, d4 * s]
    f0 = r[0] ** 2 - 4 * d2 * d2 * (u[0] ** 2 + r3 * r3 - z * z)
    f1 = 2 * r[0] * r[1] - 8 * d2 * d2 * u[0] * u[1]
    f2 = 2 * r[1] ** 2 + 2 * r[0] * r[2] - 8 * d2 * d2 * (u[1] ** 2 + u[0] * u[2])
    f3 = 6 * r[1] * r[2] + 2 * r[0] * r[3] - 8 * d2 * d2 * (3 * u[1] * u[2] + u[0] * u[3])
    scale = (abs(k0) + 2 * d4 * (d3 + r2)) ** 2 + 4 * d2 * d2 * ((d3 + d4) ** 2 + r3 * r3 + z * z)
    return np.array([f0, f1, f2, f3]), scale


def _ik_trig_coefficients(design: Design, rho: float, z: float) -> np.ndarray:
    """The coefficients ``(a0, a1, b1, a2, b2)`` that ``ik._theta3_roots`` builds for d2 != 0."""
    d2, d3, r2, r3, d4 = design.as_tuple()
    k0 = rho * rho + z * z - d2 * d2 - r3 * r3 - d3 * d3 - d4 * d4 - r2 * r2
    return np.array([
        k0 * k0 + 2 * d4 * d4 * (d3 * d3 + r2 * r2) - 4 * d2 * d2 * (d3 * d3 + d4 * d4 / 2 + r3 * r3 - z * z),
        -4 * k0 * d4 * d3 - 8 * d2 * d2 * d3 * d4,
        -4 * k0 * d4 * r2,
        2 * d4 * d4 * (d3 * d3 - r2 * r2) - 2 * d2 * d2 * d4 * d4,
        4 * d4 * d4 * d3 * r2,
    ])


def test_cuspidal_design_has_four_cusps_in_symmetric_pairs(cuspidal):
    assert cuspidal.cuspidal and not cuspidal.well_connected
    assert len(cuspidal.cusps) == 4
    pts = cuspidal.cusps[:, 2:4]
    mirrored = pts * [1, -1]
    for p in mirrored:
        assert np.abs(pts - p).max(axis=1).min() < 1e-9
    assert cuspidal.regions["4"]["components"] == 1 and cuspidal.regions["2"]["area"] > 0


def test_every_cusp_is_a_triple_root_of_the_ik_quartic(cuspidal):
    design = cuspidal.design
    for t2, t3, rho, z in cuspidal.cusps:
        f, scale = _quartic(design, rho, z, t3)
        assert np.all(np.abs(f[:3]) < 1e-8 * scale), f / scale  # f = f' = f'' = 0 ...
        assert abs(f[3]) > 1e-3 * scale  # ... and f''' != 0: multiplicity exactly 3
        # the same with the trigonometric polynomial of ik.py (up to a constant factor the same F)
        a0, a1, b1, a2, b2 = _ik_trig_coefficients(design, rho, z)
        c, s, c2, s2 = np.cos(t3), np.sin(t3), np.cos(2 * t3), np.sin(2 * t3)
        g = [a0 + a1 * c + b1 * s + a2 * c2 + b2 * s2, -a1 * s + b1 * c - 2 * a2 * s2 + 2 * b2 * c2,
             -a1 * c - b1 * s - 4 * a2 * c2 - 4 * b2 * s2]
        coeff_scale = np.abs([a0, a1, b1, a2, b2]).max()
        assert np.all(np.abs(g) < 1e-8 * coeff_scale), np.array(g) / coeff_scale
        # and the cusp's configuration reaches the point and is singular
        x, y, zc = planar_position(design, t2, t3)
        assert np.hypot(x, y) == pytest.approx(rho, abs=1e-12) and zc == pytest.approx(z, abs=1e-12)
        assert abs(det_jacobian(design, t2, t3)) < 1e-10 * design.d4 * design.length_scale ** 2

def test_nodes_of_a_general_design_are_crossings_of_two_branches():
    design = Design(d2=1.328, d3=2.381, r2=0.446, r3=2.377, d4=1.124)
    topo = classify(design, resolution=64)
    assert len(topo.cusps) == 4 and len(topo.nodes) == 2
    assert topo.voids and topo.voids[0]["kind"] == "toroidal"
    assert not topo.well_connected
    # at a node two singular configurations meet: the quartic has two double roots (F = F' = 0 at two theta3)
    t = np.linspace(-np.pi, np.pi, 20001)
    for rho, z in topo.nodes:
        f, scale = _quartic(design, rho, z, t)
        a = np.abs(f[0]) / scale
        minima = np.flatnonzero((a[1:-1] <= a[:-2]) & (a[1:-1] <= a[2:]) & (a[1:-1] < 1e-5)) + 1
        assert len(minima) >= 2, a[minima]
    r, z = topo.nodes.T
    assert np.allclose(np.sort(z), -np.sort(z)[::-1], atol=1e-6) and np.allclose(r[0], r[1], atol=1e-6)


def test_to_dict_is_json_and_checks_resolution(cuspidal):
    d = cuspidal.to_dict()
    json.dumps(d)
    assert d["cusps"] == 4 and d["cuspidal"] is True
    assert set(d["regions"]) >= {"0", "2", "4"}
    assert {"voids", "nodes", "fully_4_solution", "t_connected", "well_connected"} <= set(d)
    with pytest.raises(InvalidParameter):
        classify(preset("fig4-C"), resolution=8)


def test_reversals_that_are_not_triple_roots_are_not_cusps():
    """Two singular loops of this design end 2.49 degrees apart in theta3; joined by a threshold they made a false
    pair of cusps near (0.850, 0). Branches are now joined by continuity, and each cusp is a verified triple root."""
    from orthorobots.analysis.singular_points import is_triple_root

    design = Design(d2=1.922, d3=1.032, r2=2.002, r3=1.081, d4=2.171)
    topo = classify(design)
    assert len(topo.cusps) == 2
    for _t2, t3, rho, z in topo.cusps:
        assert is_triple_root(design, t3, rho, z)
    assert not np.any(np.abs(topo.cusps[:, 2] - 0.850) < 0.05)


@pytest.mark.slow
@settings(max_examples=15)
@given(designs(zero_probability=0.2))
def test_cusps_and_nodes_are_symmetric_about_z0(design):
    from orthorobots.analysis.singular_points import is_triple_root

    topo = classify(design, resolution=48)
    tol = 1e-6 * topo.rho_max
    for points in (topo.cusps[:, 2:4], topo.nodes):
        for rho, z in points:
            mirror = np.hypot(points[:, 0] - rho, points[:, 1] + z).min()
            assert mirror <= max(tol, 5 * topo.singular.spacing), (design, rho, z)
    for _t2, t3, rho, z in topo.cusps:
        assert is_triple_root(design, t3, rho, z)
    if design.d2 == 0:
        assert len(topo.cusps) == 0

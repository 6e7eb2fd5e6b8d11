"""The fixed-posture rule, checked by continuation of IK solutions over dense samples of the squares."""

import numpy as np
import pytest

from orthorobots import Design, InvalidParameter, preset
from orthorobots.analysis.pipeline import AnalysisOptions, analyze
from orthorobots.robot.ik import section_ik
from orthorobots.robot.kinematics import planar_jacobian

H_EXAMPLE = Design(r2=2.5, r3=1.0, d4=1.8)  # the example of issue 12


def _kinv(design, t2, t3):
    sigma = np.linalg.svd(planar_jacobian(design, t2, t3), compute_uv=False)
    return sigma[..., 2] / sigma[..., 0]


def continued_branch_min_kinv(design, square, start, n=41):
    """Follow one IK branch over an n x n grid of the square by continuation (nearest solution in joint space,
    row by row from the centre's solution ``start``); return the smallest k^-1 met and the largest joint jump."""
    r0, r1, z0, z1 = square.bounds
    rho, z = np.linspace(r0, r1, n), np.linspace(z0, z1, n)
    rr, zz = np.meshgrid(rho, z)
    t2, t3, count = section_ik(design, rr.ravel(), zz.ravel())
    assert count.min() > 0
    t2, t3 = t2.reshape(n, n, 4), t3.reshape(n, n, 4)
    chosen = np.zeros((n, n, 2))
    jump = 0.0
    centre = (n // 2, n // 2)

    def nearest(i, j, ref):
        d = np.hypot(np.angle(np.exp(1j * (t2[i, j] - ref[0]))), np.angle(np.exp(1j * (t3[i, j] - ref[1]))))
        k = int(np.nanargmin(d))
        return np.array([t2[i, j, k], t3[i, j, k]]), float(d[k])

    chosen[centre], _ = nearest(*centre, start)
    order = [(i, j) for i in range(n) for j in range(n)]
    order.sort(key=lambda ij: max(abs(ij[0] - centre[0]), abs(ij[1] - centre[1])))
    for i, j in order[1:]:
        ni = i + int(np.sign(centre[0] - i))
        nj = j + int(np.sign(centre[1] - j))
        chosen[i, j], d = nearest(i, j, chosen[ni, nj])
        jump = max(jump, d)
    return float(_kinv(design, chosen[..., 0], chosen[..., 1]).min()), jump


@pytest.fixture(scope="module")
def h_example():
    return analyze(H_EXAMPLE, options=AnalysisOptions(backend="closed-form", both_postures=True))


def test_the_any_square_has_no_single_good_branch(h_example):
    """Issue 12: the paper's rule gives edge 2.1706 with k^-1 > 0.25 everywhere, but no branch keeps it."""
    square = h_example.rdw
    assert h_example.posture == "any" and square.edge == pytest.approx(2.1706, abs=2e-3)
    t2, t3, count = section_ik(H_EXAMPLE, [square.center[0]], [square.center[1]])
    worst = [continued_branch_min_kinv(H_EXAMPLE, square, (t2[0, k], t3[0, k]))[0] for k in range(count[0])]
    assert max(worst) < 0.25 and max(worst) == pytest.approx(0.228, abs=0.01)


def test_the_fixed_square_keeps_one_branch_above_kmin(h_example):
    fixed = h_example.rdw_other
    assert 0 < fixed.edge < h_example.rdw.edge
    branch = h_example.branch
    kinv, jump = continued_branch_min_kinv(H_EXAMPLE, fixed, (branch["theta2"], branch["theta3"]))
    assert kinv > 0.25 and jump < 0.25  # continuous: neighbouring samples are close in joint space
    d = h_example.to_dict()
    assert set(d["eta_by_posture"]) == {"any", "fixed"} and d["eta_by_posture"]["fixed"] < d["eta"]


def test_fixed_equals_any_when_the_branches_share_k():
    """Types B1, C, E: every IK solution has the same k^-1, so the two rules give the same square."""
    result = analyze(preset("fig12-C"), options=AnalysisOptions(backend="closed-form", both_postures=True))
    assert result.rdw_other.edge == pytest.approx(result.rdw.edge, rel=1e-6)


def test_fixed_posture_option_and_errors():
    result = analyze(preset("fig12-H"), backend="closed-form", posture="fixed")
    assert result.posture == "fixed" and result.rdw_other is None and result.branch["det_sign"] in (-1, 1)
    with pytest.raises(InvalidParameter, match=r"^posture="):
        analyze(preset("fig12-H"), posture="best")
    with pytest.raises(InvalidParameter, match=r"^posture="):
        analyze(preset("fig12-H"), posture="fixed", method="paper")


def test_components_equal_scipy_labels_joined_across_the_wrap():
    """posture._components against scipy.ndimage.label per sign, with the pieces that meet across a periodic edge
    joined when their signs agree (and never across a sign change: a + and a - region touching at the wrap are
    different aspects)."""
    from scipy.ndimage import label

    from orthorobots.analysis.posture import _components

    rng = np.random.default_rng(61)
    for trial in range(40):
        shape = tuple(int(v) for v in rng.integers(2, 40, 2))
        sign = rng.choice([-1, 0, 1], size=shape, p=[0.45, 0.1, 0.45])
        periodic = (bool(trial % 2), bool(trial // 2 % 2))
        got = _components(sign, periodic)
        # Reference: scipy per sign, then union-find over the wrap pairs of equal sign, numbered like _components.
        labels = np.zeros(shape, dtype=int)
        count, plus = 0, 0
        for s in (1, -1):
            lab, m = label(sign == s)
            labels[lab > 0] = lab[lab > 0] + count
            count += m
            if s == 1:
                plus = count  # labels 1..plus have sign +1
        parent = list(range(count + 1))

        def find(a, parent=parent):
            while parent[a] != a:
                a = parent[a]
            return a

        pairs = []
        if periodic[0]:
            pairs.append((labels[:, 0], labels[:, -1]))
        if periodic[1]:
            pairs.append((labels[0, :], labels[-1, :]))
        for a_side, b_side in pairs:
            for a, b in zip(a_side, b_side, strict=True):
                if a and b and (a <= plus) == (b <= plus) and find(a) != find(b):
                    ra, rb = find(a), find(b)
                    parent[max(ra, rb)] = min(ra, rb)
        roots = np.array([find(i) for i in range(count + 1)])
        _, compact = np.unique(roots, return_inverse=True)
        expected = compact[labels]
        assert np.array_equal(got, expected), (trial, periodic)
        for k in range(1, got.max() + 1):
            assert len(set(sign[got == k].tolist())) == 1  # one sign per aspect

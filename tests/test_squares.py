"""The square searches: the batched compass search and the obstacle windows give exactly the plain search's
results."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import orthorobots.analysis.squares as squares
from orthorobots.analysis.squares import Obstacles, pattern_search, pattern_search_many


def _cases(seed: int, count: int):
    rng = np.random.default_rng(seed)
    for trial in range(count):
        points = rng.uniform(0, 1, (int(rng.integers(5, 2500)), 2))
        yield Obstacles(points, wall=bool(trial % 2)), rng.uniform(0, 1, (6, 2))


def test_batched_search_equals_one_search_per_start():
    for obstacles, starts in _cases(41, 40):
        centers, halves = pattern_search_many(obstacles, starts, 0.05, 1e-5)
        for start, center, half in zip(starts, centers, halves, strict=True):
            one_center, one_half = pattern_search(obstacles, start, 0.05, 1e-5)
            assert np.array_equal(center, one_center) and half == one_half


def test_windows_change_nothing(monkeypatch):
    """Cutting the obstacles to a window around the search is exact: the same centres without the windows."""
    cases = list(_cases(42, 30))
    windowed = [pattern_search_many(o, s, 0.05, 1e-5) for o, s in cases]

    class Everything:
        def __init__(self, obstacles):
            self.obstacles = obstacles

        def near(self, center, value, step):
            return self.obstacles

    monkeypatch.setattr(squares, "_Window", Everything)
    for (obstacles, starts), (centers, halves) in zip(cases, windowed, strict=True):
        plain_centers, plain_halves = pattern_search_many(obstacles, starts, 0.05, 1e-5)
        assert np.array_equal(centers, plain_centers) and np.array_equal(halves, plain_halves)


def test_search_result_is_a_free_square_and_locally_best():
    """The found half-edge is the exact free distance at the centre, and no nearby centre is clearly better."""
    rng = np.random.default_rng(43)
    for obstacles, starts in _cases(44, 10):
        centers, halves = pattern_search_many(obstacles, starts, 0.05, 1e-6)
        assert np.allclose(obstacles.distance(centers), halves, rtol=0, atol=1e-15)
        for center, half in zip(centers, halves, strict=True):
            nearby = center + rng.uniform(-1e-3, 1e-3, (200, 2))
            assert obstacles.distance(nearby).max() <= half + 2e-3


@pytest.mark.parametrize("count", [0, 1, 2])
def test_batched_search_with_few_starts(count):
    """Zero, one and two starts: the batch gives each start's own search result (the batch's edge cases)."""
    obstacles = Obstacles(np.random.default_rng(45).uniform(0, 1, (50, 2)))
    starts = np.random.default_rng(46).uniform(0.2, 0.8, (count, 2))
    centers, halves = pattern_search_many(obstacles, starts, 0.05, 1e-5)
    assert centers.shape == (count, 2) and halves.shape == (count,)
    for start, center, half in zip(starts, centers, halves, strict=True):
        one_center, one_half = pattern_search(obstacles, start, 0.05, 1e-5)
        assert np.array_equal(center, one_center) and half == one_half
        assert half > 0 and half == pytest.approx(obstacles.distance(center[None])[0], abs=1e-15)


def test_chessboard_distance_and_peak_filter_equal_scipy():
    from scipy.ndimage import distance_transform_cdt, maximum_filter

    from orthorobots.analysis.squares import _max3x3, chessboard_distance

    rng = np.random.default_rng(46)
    for trial in range(30):
        shape = tuple(int(v) for v in rng.integers(1, 60, 2))
        mask = rng.random(shape) < (0.5 + 0.5 * trial / 30)
        expected = distance_transform_cdt(np.pad(mask, 1), metric="chessboard")[1:-1, 1:-1]
        got = chessboard_distance(mask)
        assert np.array_equal(got, expected)
        values = got.astype(float)
        assert np.array_equal(_max3x3(values), maximum_filter(values, size=3))


def test_reach_is_the_largest_distance_of_the_forward_kinematics():
    """``reach`` (a 1-D closed form in theta3) against an independent route: the largest ``rho`` of the DH forward
    kinematics over joint space, found by a dense grid in (theta2, theta3) refined by Nelder-Mead (to 1e-12)."""
    from scipy.optimize import minimize

    from orthorobots.robot.design import Design
    from orthorobots.robot.kinematics import make_kinematics, reach

    rng = np.random.default_rng(47)
    grid = np.linspace(-np.pi, np.pi, 361)
    t2, t3 = (a.ravel() for a in np.meshgrid(grid, grid))
    for _ in range(12):
        d2, d3, r2, r3 = rng.uniform(0, 2, 4)
        design = Design(d2=d2, d3=d3, r2=r2, r3=r3, d4=rng.uniform(0.2, 2))
        kin = make_kinematics(design, "closed-form")

        def rho(q2, q3, kin=kin):
            q = np.stack([np.zeros_like(np.atleast_1d(q2)), np.atleast_1d(q2), np.atleast_1d(q3)], axis=-1)
            p = kin.positions(q)
            return np.hypot(p[:, 0], p[:, 1])

        values = rho(t2, t3)
        k = int(np.argmax(values))
        best = minimize(lambda q, rho=rho: -rho(q[0], q[1])[0], [t2[k], t3[k]], method="Nelder-Mead",
                        options={"xatol": 1e-12, "fatol": 1e-15, "maxiter": 4000})
        rho_max, z_max = reach(design)
        assert values.max() <= rho_max * (1 + 1e-12)
        assert rho_max == pytest.approx(-best.fun, rel=1e-10)
        z = kin.positions(np.stack([np.zeros_like(t2), t2, t3], axis=-1))[:, 2]
        assert np.abs(z).max() <= z_max * (1 + 1e-12) and np.abs(z).max() == pytest.approx(z_max, rel=1e-3)


@settings(max_examples=300)
@given(r=st.floats(-1e5, 1e5), z=st.floats(-1e5, 1e5), edge=st.floats(1e-9, 1e4), n=st.integers(2, 400))
def test_square_samples_and_perimeter_are_those_of_np_linspace(r, z, edge, n):
    """The sample points (of the polish, the paper's scan and the proofs' checks) are built without np.linspace's
    overhead: the same points, bit for bit, as the grid of np.linspace and the boundary walk on np.linspace(0, 1)."""
    square = squares.Square(center=(r, z), edge=edge)
    r0, r1, z0, z1 = square.bounds
    assume(r0 != r1 and z0 != z1)
    grid = np.column_stack([np.tile(np.linspace(r0, r1, n), n), np.repeat(np.linspace(z0, z1, n), n)])
    assert np.array_equal(square.samples(n), grid)
    t = np.linspace(0.0, 1.0, n)[:-1]
    walk = np.concatenate([np.column_stack([r0 + (r1 - r0) * t, np.full_like(t, z0)]),
                           np.column_stack([np.full_like(t, r1), z0 + (z1 - z0) * t]),
                           np.column_stack([r1 - (r1 - r0) * t, np.full_like(t, z1)]),
                           np.column_stack([np.full_like(t, r0), z1 - (z1 - z0) * t])])
    assert np.array_equal(square.perimeter(n), walk)


@pytest.mark.parametrize("engine_name", ["numpy", "numba"])
def test_obstacles_from_columns_are_the_obstacles_from_points(engine_name):
    """The search's obstacle sets built from columns (the curves' rho and z, no copy as pairs) answer as those built
    from points, in both engines; the missing form is built on first use."""
    from orthorobots import engine

    rng = np.random.default_rng(7)
    points = rng.uniform(0, 1, (500, 2))
    a, b = Obstacles(points), Obstacles(columns=(points[:, 0], points[:, 1]))
    assert np.array_equal(a.points, b.points) and np.array_equal(a.xs, b.xs) and np.array_equal(a.zs, b.zs)
    b = Obstacles(columns=(points[:, 0].copy(), points[:, 1].copy()))
    with engine.use(engine_name):
        centers = rng.uniform(0, 1, (20, 2))
        assert np.array_equal(a.distance(centers), b.distance(centers))
        (ca, ha), (cb, hb) = pattern_search(a, centers[0], 0.05, 1e-7), pattern_search(b, centers[0], 0.05, 1e-7)
        assert np.array_equal(ca, cb) and ha == hb
    with pytest.raises(TypeError):
        Obstacles()

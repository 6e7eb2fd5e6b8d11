"""orthorobots design: the smallest design for a task, checked by an independent IK sampler written here."""

from __future__ import annotations

import json

import numpy as np
import pytest

from orthorobots.cli import main
from orthorobots.exceptions import InvalidParameter
from orthorobots.search.task import Task, TaskOptions, design_for_task

KMIN = 0.25
TASK = Task(rho=(1.0, 1.6), z=(-0.3, 0.3))
QUICK = {"generations": 2, "popsize": 4}


# -- an independent route: IK by a theta3 scan of the closed-form geometry, Jacobians by finite differences, SVD ----
def _planar(lengths, t2, t3):
    d2, d3, r2, r3, d4 = lengths
    u = d3 + np.cos(t3) * d4
    return d2 + np.cos(t2) * u + r3 * np.sin(t2), r2 + np.sin(t3) * d4, -np.sin(t2) * u + r3 * np.cos(t2)


def _solutions(lengths, rho, z, m=2881):
    """All (theta2, theta3) reaching (rho, z): for each theta3 the tip runs over a circle of radius
    R = hypot(d3 + d4 c3, r3) about (d2, 0) in the (x, z) plane, so x = d2 +- sqrt(R^2 - z^2) and theta3 solves
    x^2 + y^2 = rho^2 (sign changes on a fine theta3 grid, refined by bisection)."""
    d2, d3, r2, r3, d4 = lengths

    def f(t3, sign):
        u = d3 + d4 * np.cos(t3)
        h = u * u + r3 * r3 - z * z
        x = d2 + sign * np.sqrt(np.maximum(h, 0.0))
        y = r2 + d4 * np.sin(t3)
        return np.where(h >= 0, x * x + y * y - rho * rho, np.nan), x

    grid = np.linspace(-np.pi, np.pi, m)
    out = []
    for sign in (1.0, -1.0):
        values, _ = f(grid, sign)
        idx = np.flatnonzero(np.isfinite(values[:-1]) & np.isfinite(values[1:]) & (values[:-1] * values[1:] < 0))
        for i in idx:
            lo, hi = grid[i], grid[i + 1]
            flo = values[i]
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                fm, _ = f(mid, sign)
                if np.sign(fm) == np.sign(flo):
                    lo, flo = mid, fm
                else:
                    hi = mid
            t3 = 0.5 * (lo + hi)
            _, x = f(t3, sign)
            u = d3 + d4 * np.cos(t3)
            rr = u * u + r3 * r3
            c2, s2 = ((x - d2) * u + z * r3) / rr, ((x - d2) * r3 - z * u) / rr
            out.append((float(np.arctan2(s2, c2)), float(t3)))
    return out


def _kinv(lengths, t2, t3, h=1e-6):
    x, y, _z = _planar(lengths, t2, t3)
    cols = [np.array([-y, x, 0.0])]
    for dt2, dt3 in ((h, 0.0), (0.0, h)):
        p = np.array(_planar(lengths, t2 + dt2, t3 + dt3))
        q = np.array(_planar(lengths, t2 - dt2, t3 - dt3))
        cols.append((p - q) / (2 * h))
    sigma = np.linalg.svd(np.column_stack(cols), compute_uv=False)
    return sigma[-1] / sigma[0]


def independent_check(design, task: Task, kmin: float, n: int = 25) -> tuple[bool, float]:
    """Every sample of the rectangle (n per side, and an n x n interior grid) reached, one constant solution count,
    and the best k^-1 over the solutions > kmin; returns (passed, smallest best k^-1)."""
    lengths = design.as_tuple()
    a, b, c, d = task.bounds
    rr, zz = np.meshgrid(np.linspace(a, b, n), np.linspace(c, d, n))  # the grid includes the boundary
    counts, worst = set(), np.inf
    for rho, z in zip(rr.ravel(), zz.ravel(), strict=True):
        sols = _solutions(lengths, rho, z)
        counts.add(len(sols))
        best = max((_kinv(lengths, t2, t3) for t2, t3 in sols), default=0.0)
        worst = min(worst, best)
    return (len(counts) == 1 and 0 not in counts and worst > kmin), float(worst)


def test_independent_checker_knows_the_paper_lune():
    """Type C r2 = 1, d4 = 1.5 (Fig. 4): four solutions inside the lune, none beyond rho = 2.5."""
    from orthorobots.robot.design import Design

    design = Design(r2=1.0, d4=1.5)
    assert len(_solutions(design.as_tuple(), 1.5, 0.0)) == 4
    assert _solutions(design.as_tuple(), 2.6, 0.0) == []


@pytest.fixture(scope="module")
def c_task():
    return design_for_task(TASK, kmin=KMIN, selector="C", seed=0, certify=False, **QUICK)


def test_task_inside_the_design_by_an_independent_route(c_task):
    best = c_task.best
    assert best is not None and best.design.type == "C"
    passed, worst = independent_check(best.design, TASK, KMIN)
    assert passed, f"smallest best k^-1 on the task {worst:.4f} <= kmin"
    assert best.check.passed and best.check.min_kinv_minus_kmin > 0
    assert best.rho_max == pytest.approx(best.analysis.rho_max, rel=1e-9)


def test_design_is_minimal_within_two_percent(c_task):
    smaller = c_task.best.design.scaled(0.98)
    passed, worst = independent_check(smaller, TASK, KMIN)
    assert not passed, f"the design scaled by 0.98 still holds the task (worst k^-1 {worst:.4f})"


def test_deterministic_for_a_seed(c_task):
    again = design_for_task(TASK, kmin=KMIN, selector="C", seed=0, certify=False, jobs=2, **QUICK)
    assert again.best.design == c_task.best.design


def test_cli_design_writes_urdf_plot_and_json(tmp_path, capsys):
    urdf, png = tmp_path / "robot.urdf", tmp_path / "section.png"
    code = main(["design", "--rho", "1:1.6", "--z=-0.3:0.3", "--type", "C", "--quick", "--jobs", "1", "--json",
                 "--no-progress", "-o", str(urdf), "--plot", str(png)])
    assert code == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["feasible"] and payload["overall"]["certificate"]["passed"]
    assert "<robot" in urdf.read_text() and png.stat().st_size > 10_000
    from orthorobots.robot.design import Design

    design = Design(**payload["overall"]["design"])
    assert independent_check(design, TASK, KMIN)[0]


def test_points_are_revolved_into_their_bounding_rectangle(tmp_path, capsys):
    rng = np.random.default_rng(7)
    phi = rng.uniform(0, 2 * np.pi, 40)
    rho, z = rng.uniform(1.0, 1.6, 40), rng.uniform(-0.3, 0.3, 40)
    pts = np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])
    path = tmp_path / "task.csv"
    path.write_text("x,y,z\n" + "\n".join(",".join(f"{v:.17g}" for v in p) for p in pts) + "\n")
    task = Task.from_csv(path)
    np.testing.assert_allclose(task.bounds, (rho.min(), rho.max(), z.min(), z.max()), rtol=0, atol=1e-12)
    code = main(["design", "--points", str(path), "--type", "C", "--quick", "--jobs", "1", "--json", "--no-progress",
                 "--no-certify"])
    assert code == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["task"]["source"].startswith("bounding rectangle of 40 points")
    from orthorobots.robot.design import Design

    assert independent_check(Design(**payload["overall"]["design"]), task, KMIN)[0]


def test_rectangle_on_the_axis_is_infeasible(capsys):
    code = main(["design", "--rho", "0:1", "--z=-0.2:0.2", "--type", "C", "--quick", "--no-progress"])
    assert code == 1
    err = capsys.readouterr().err
    assert "no design found" in err and "rho = 0" in err


def test_too_tall_rectangle_reports_the_nearest_miss(capsys):
    code = main(["design", "--rho", "1:1.1", "--z=-5:5", "--type", "C", "--quick", "--jobs", "1", "--no-progress"])
    assert code == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nearest miss" in err[0] and "r2,d4 (C)" in err[0]


@pytest.mark.parametrize("argv", [["--rho", "2:1", "--z", "0:1"], ["--rho=-1:1", "--z", "0:1"], ["--z", "0:1"],
                                  ["--rho", "1:2", "--z", "0:1", "--points", "x.csv"],
                                  ["--rho", "1:2", "--z", "0:1", "--family", "r3,d4"]])
def test_bad_arguments_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as info:
        main(["design", *argv])
    assert info.value.code == 2
    assert len(capsys.readouterr().err.strip().splitlines()) >= 1


def test_bad_task_values_name_the_parameter(tmp_path):
    with pytest.raises(InvalidParameter, match="rho"):
        Task(rho=(-1.0, 1.0), z=(0.0, 1.0))
    with pytest.raises(InvalidParameter, match="z"):
        Task(rho=(1.0, 2.0), z=(1.0, 1.0))
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y,z\n1,2\n")
    with pytest.raises(InvalidParameter, match="--points"):
        Task.from_csv(bad)


def test_task_options_and_a_conflicting_keyword_are_refused():
    options = TaskOptions(kmin=0.3, seed=2)
    with pytest.raises(InvalidParameter, match=r"^kmin=0\.25 .*options="):
        design_for_task(TASK, options, kmin=0.25, selector="C")
    with pytest.raises(InvalidParameter, match=r"^kinv_margin="):
        TaskOptions(kmin=0.5, kinv_margin=0.5)
    with pytest.raises(InvalidParameter, match=r"^seed="):
        TaskOptions(seed=-1)
    result = design_for_task(Task(rho=(0.0, 1.0), z=(0.0, 1.0)), options, kmin=0.3, seed=2, selector="C")
    assert result.options is options and result.kmin == 0.3 and "rho = 0" in result.reason

import json

import numpy as np
import pytest

from orthorobots import Design, InvalidParameter, preset
from orthorobots.analysis.chain import chain_from_robot, chain_from_urdf, chain_section_ik
from orthorobots.analysis.pipeline import analyze
from orthorobots.analysis.report import format_analysis
from orthorobots.robot.ik import section_ik
from orthorobots.robot.urdf import urdf_string

UR5_JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint")
JSON_KEYS = {"robot", "joints", "tip", "kmin", "method", "rho_max", "regular", "rdw", "eta", "regular_ratio"}


@pytest.fixture(scope="module")
def ur5_chain():
    return chain_from_robot("ur5", UR5_JOINTS, "wrist_1_link")


@pytest.fixture(scope="module")
def ur5(ur5_chain):
    return analyze(ur5_chain)


def test_ur5_frames_and_limits(ur5_chain):
    frames = [f.name for f in ur5_chain.model.frames]
    assert "wrist_1_link" in frames and "tool0" in frames
    # the UR5's limits are [-2 pi, 2 pi] and [-pi, pi]: none is narrower than a full turn, so all are unlimited
    assert ur5_chain.limits == (None, None, None)
    np.testing.assert_allclose(ur5_chain.box, [[-np.pi, np.pi], [-np.pi, np.pi]])


@pytest.mark.parametrize("source", ["ur5", "fig12-G"])
def test_vectorised_kinematics_match_pinocchio(source, ur5_chain):
    if source == "ur5":
        chain = ur5_chain
    else:
        chain = chain_from_urdf(urdf_string(preset(source)), ["joint1", "joint2", "joint3"], "tip")
    rng = np.random.default_rng(3)
    q = rng.uniform(-np.pi, np.pi, (25, 3))
    at_zero = q.copy()
    at_zero[:, 0] = 0.0
    np.testing.assert_allclose(chain.position(q[:, 1], q[:, 2]), chain.pinocchio_positions(at_zero), atol=1e-12)
    np.testing.assert_allclose(chain.jacobian(q[:, 1], q[:, 2]), chain.pinocchio_jacobians(at_zero), atol=1e-12)
    # theta1 rotates about the first axis: rho and z do not change
    p = chain.pinocchio_positions(q)
    rho, z = chain.section_point(q[:, 1], q[:, 2])
    np.testing.assert_allclose(np.hypot(p[:, 0], p[:, 1]), rho, atol=1e-12)
    np.testing.assert_allclose(p[:, 2], z, atol=1e-12)


def test_numeric_ik_finds_every_closed_form_solution():
    design = Design(d2=1.0, d3=2.0, r2=1.0, r3=0.0, d4=1.5)  # cuspidal: regions with 0, 2 and 4 solutions
    chain = chain_from_urdf(urdf_string(design), ["joint1", "joint2", "joint3"], "tip")
    rng = np.random.default_rng(0)
    rho, z = rng.uniform(0, 4.7, 1500), rng.uniform(-3.5, 3.5, 1500)
    t2, t3, count = chain_section_ik(chain, rho, z)
    _, _, expected = section_ik(design, rho, z)
    assert set(np.unique(expected)) == {0, 2, 4}
    assert (count != expected).sum() <= 1
    valid = np.isfinite(t2)
    r, zz = chain.section_point(t2[valid], t3[valid])
    np.testing.assert_allclose(r, np.repeat(rho, count), atol=1e-9)
    np.testing.assert_allclose(zz, np.repeat(z, count), atol=1e-9)


@pytest.mark.slow
def test_ur5_analysis(ur5, ur5_chain):
    d = ur5.to_dict()
    assert JSON_KEYS <= set(d)
    json.dumps(d)
    assert d["method"] == "global" and d["joints"] == list(UR5_JOINTS) and d["tip"] == "wrist_1_link"
    assert 0 < ur5.eta < 1 and 0 < ur5.rdw.edge <= ur5.regular.edge
    # reach: shoulder-to-wrist-1 distance with the arm stretched, the lateral offset included
    assert ur5.rho_max == pytest.approx(np.hypot(0.425 + 0.39225, 0.13585 - 0.1197), rel=1e-6)
    assert "eta" in format_analysis(ur5) and "shoulder_lift_joint" in format_analysis(ur5)


def test_ur5_fk_of_numeric_ik_with_pinocchio(ur5, ur5_chain):
    rng = np.random.default_rng(1)
    pts = rng.uniform([0.05, -0.7], [0.8, 0.7], (60, 2))
    t2, t3, count = chain_section_ik(ur5_chain, pts[:, 0], pts[:, 1])
    assert count.max() == 4
    valid = np.isfinite(t2)
    q = np.column_stack([np.zeros(valid.sum()), t2[valid], t3[valid]])
    p = ur5_chain.pinocchio_positions(q)
    np.testing.assert_allclose(np.column_stack([np.hypot(p[:, 0], p[:, 1]), p[:, 2]]),
                               np.repeat(pts, count, axis=0), atol=1e-10)


def test_ur5_certificate_like_check(ur5, ur5_chain):
    """Dense samples of the squares, numeric IK, Pinocchio Jacobians: k^-1 > kmin in the RDW, no singularity."""
    for square, need_kmin in ((ur5.rdw, True), (ur5.regular, False)):
        pts = square.samples(21)
        t2, t3, count = chain_section_ik(ur5_chain, pts[:, 0], pts[:, 1])
        assert count.min() == count.max() > 0  # a constant number of solutions: no singular curve crossed
        valid = np.isfinite(t2)
        q = np.column_stack([np.zeros(valid.sum()), t2[valid], t3[valid]])
        jac = ur5_chain.pinocchio_jacobians(q)
        sv = np.linalg.svd(jac, compute_uv=False)
        kinv = np.full(t2.shape, -1.0)
        kinv[valid] = sv[:, 2] / sv[:, 0]
        assert np.abs(np.linalg.det(jac)).min() > 0
        if need_kmin:
            assert kinv.max(axis=1).min() > ur5.kmin
    # no sign change of det J on a joint grid maps strictly inside the regular square
    t = np.linspace(-np.pi, np.pi, 401)
    g2, g3 = np.meshgrid(t, t)
    det = ur5_chain.det(g2, g3)
    i, j = np.nonzero(det[:, :-1] * det[:, 1:] < 0)
    rho, z = ur5_chain.section_point((g2[i, j] + g2[i, j + 1]) / 2, g3[i, j])
    r0, r1, z0, z1 = ur5.regular.bounds
    assert not np.any((rho > r0) & (rho < r1) & (z > z0) & (z < z1))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["fig4-C", "fig12-C", "fig12-E"])
def test_chain_of_the_generated_urdf_matches_the_closed_form_analysis(name):
    """The chain route (numeric IK, traced singular curves, Pinocchio's model) against the closed form: eta to 1e-4.

    Type C's ``c3^2`` factor of det J is a double zero: the chain traces it as well (points with cos theta3 = 0).
    """
    chain = chain_from_urdf(urdf_string(preset(name)), ["joint1", "joint2", "joint3"], "tip")
    result = analyze(chain)
    reference = analyze(preset(name), backend="closed-form")
    assert result.rho_max == pytest.approx(reference.rho_max, rel=1e-9)
    assert result.eta == pytest.approx(reference.eta, abs=1e-4)
    assert result.regular_ratio == pytest.approx(reference.regular_ratio, abs=1e-3)
    if name != "fig12-E":
        assert np.any(np.abs(np.cos(result.singular.theta3)) < 1e-9)  # the double zero c3 = 0 is traced


def test_limits_are_used_when_narrower_than_a_turn():
    chain = chain_from_robot("panda")
    assert chain.joints == ("panda_joint1", "panda_joint2", "panda_joint4")
    assert all(lim is not None for lim in chain.limits)
    np.testing.assert_allclose(chain.box, [chain.limits[1], chain.limits[2]])
    _, t3, count = chain_section_ik(chain, [0.4, 0.5], [0.1, -0.2])
    assert count.min() > 0 and np.all(t3[np.isfinite(t3)] <= chain.limits[2][1])


@pytest.mark.parametrize(("joints", "tip"), [
    (("shoulder_pan_joint", "nope", "elbow_joint"), "wrist_1_link"),
    (UR5_JOINTS, "no_such_frame"),
    (("elbow_joint", "shoulder_lift_joint", "shoulder_pan_joint"), "wrist_1_link"),
    (UR5_JOINTS[:2], "wrist_1_link"),
])
def test_bad_chains_are_invalid_parameters(ur5_chain, joints, tip):
    with pytest.raises(InvalidParameter):
        from orthorobots.analysis.chain import chain_from_model

        chain_from_model(ur5_chain.model, joints, tip)


def test_unknown_robot_and_missing_file():
    with pytest.raises(InvalidParameter):
        chain_from_robot("no-such-robot")
    with pytest.raises(InvalidParameter):
        chain_from_urdf("/nonexistent/robot.urdf", ["a", "b", "c"], "tip")


PARALLEL_URDF = """<?xml version="1.0"?>
<robot name="planar3r">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="tip"/>
  <joint name="a" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="1" velocity="1"/></joint>
  <joint name="b" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="1 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="1" velocity="1"/></joint>
  <joint name="c" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="1 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="1" velocity="1"/></joint>
  <joint name="t" type="fixed"><parent link="l3"/><child link="tip"/><origin xyz="1 0 0"/></joint>
</robot>
"""


@pytest.mark.parametrize(("args", "message"), [
    (["--joints", "joint1,joint1,joint1", "--tip", "tip"], "three distinct joints"),
    (["--joints", "joint1,joint2,joint2", "--tip", "tip"], "three distinct joints"),
    (["--joints", "joint1,joint2,joint3", "--tip", "joint3"], "off the axis of the last joint"),
    (["--joints", "joint3,joint2,joint1", "--tip", "tip"], "one serial chain"),
    (["--joints", "a,b,c", "--tip", "tip"], "singular everywhere"),
])
def test_degenerate_chains_are_refused_quickly(tmp_path, args, message):
    import subprocess
    import sys
    import time

    ours = tmp_path / "c.urdf"
    ours.write_text(urdf_string(preset("fig12-C")))
    planar = tmp_path / "planar.urdf"
    planar.write_text(PARALLEL_URDF)
    path = planar if args[1] == "a,b,c" else ours
    started = time.perf_counter()
    result = subprocess.run([sys.executable, "-m", "orthorobots", "analyze", "--urdf", str(path), *args],
                            capture_output=True, text=True, timeout=60)
    assert time.perf_counter() - started < 5.0
    assert result.returncode == 2 and result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], result.stderr


def test_chain_results_satisfy_the_invariants(ur5):
    """Edges below the reach and the height, centres reachable, the RDW centre well conditioned."""
    from orthorobots.analysis.pipeline import check_invariants

    check_invariants(ur5)
    assert ur5.regular.edge <= min(ur5.rho_max, ur5.z_max - ur5.z_min)


def _rasterised_squares(urdf_path, names, moving, kmin, n=1500, cells=160):
    """An independent route to a chain's two squares: the joints read by yourdfpy (not Pinocchio), forward
    kinematics written here, an n x n grid of the two moving joints (over their limits, or a full turn) rasterised
    into cells of rho_max / cells; the largest square of cells holding a sample with k^-1 > kmin (SVD) and no sign
    change of det J nor image of a joint-limit face.  Returns (rho_max, h, d_rdw, d_reg): the squares' edges lie
    between (2d - 1) h and (2d + 1) h."""
    import yourdfpy
    from scipy.ndimage import distance_transform_cdt

    urdf = yourdfpy.URDF.load(urdf_path, load_meshes=False, build_scene_graph=False,
                              build_collision_scene_graph=False)
    joints = [urdf.joint_map[name] for name in names]

    def rot(a, q):
        k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]], float)
        q = np.asarray(q, float)
        s, c = np.sin(q)[..., None, None], np.cos(q)[..., None, None]
        return np.eye(3) + s * k + (1 - c) * (k @ k)

    periodic = []
    axes = []
    for name in moving:
        lim = urdf.joint_map[name].limit
        limited = lim is not None and lim.upper - lim.lower < 2 * np.pi - 1e-9
        periodic.append(not limited)
        axes.append(np.linspace(lim.lower, lim.upper, n) if limited
                    else np.linspace(-np.pi, np.pi, n, endpoint=False))
    qa, qb = (a.ravel() for a in np.meshgrid(*axes))
    rotation, position = np.eye(3), np.zeros(3)
    columns, first = [], None
    for joint in joints[:-1]:
        position = position + rotation @ joint.origin[:3, 3] if rotation.ndim == 2 else \
            position + np.einsum("nij,j->ni", rotation, joint.origin[:3, 3])
        rotation = rotation @ joint.origin[:3, :3]
        if joint.name == names[0]:
            first = position.copy()
        if joint.name in (names[0], *moving):
            axis = rotation @ joint.axis if rotation.ndim == 2 else np.einsum("nij,j->ni", rotation, joint.axis)
            columns.append((np.broadcast_to(axis, (len(qa), 3)), np.broadcast_to(position, (len(qa), 3))))
        if joint.name in moving:
            rotation = rotation @ rot(joint.axis, qa if joint.name == moving[0] else qb)
    tip = position + np.einsum("nij,j->ni", rotation, joints[-1].origin[:3, 3])
    jac = np.stack([np.cross(w, tip - o) for w, o in columns], axis=-1)
    sigma = np.linalg.svd(jac, compute_uv=False)
    kinv = sigma[:, 2] / sigma[:, 0]
    rho, z = np.hypot(tip[:, 0] - first[0], tip[:, 1] - first[1]), tip[:, 2] - first[2]
    det = np.linalg.det(jac).reshape(n, n)
    rho_max = rho.max()
    h = rho_max / cells
    nz = int(np.ceil(np.abs(z).max() / h)) + 1
    col, row = np.floor(rho / h).astype(int), np.floor(z / h).astype(int) + nz
    best = np.full((2 * nz + 1, cells + 2), -1.0)
    np.maximum.at(best, (row, col), kinv)
    singular = np.zeros(best.shape, bool)
    index = np.arange(n * n).reshape(n, n)
    for axis_index, wrap in ((0, periodic[1]), (1, periodic[0])):
        other = np.roll(det, -1, axis_index)
        changes = det * other < 0
        if not wrap:  # no neighbour across the limits
            edge = [slice(None)] * 2
            edge[axis_index] = -1
            changes[tuple(edge)] = False
        i = np.flatnonzero(changes.ravel())
        singular[row[i], col[i]] = True
    for k, wrap in enumerate(periodic):  # images of the joint-limit faces bound the workspace like singularities
        if not wrap:
            face = np.concatenate([index[:, 0], index[:, -1]]) if k == 0 else np.concatenate([index[0], index[-1]])
            singular[row[face], col[face]] = True

    def largest(mask):
        return distance_transform_cdt(np.pad(mask, 1), metric="chessboard")[1:-1, 1:-1].max()

    return rho_max, h, largest((best > kmin) & ~singular), largest((best >= 0) & ~singular)


@pytest.mark.slow
def test_ur5_against_a_dense_forward_rasterisation(ur5):
    """The UR5's squares against :func:`_rasterised_squares` (independent of the chain code and of Pinocchio)."""
    from example_robot_data.robots_loader import UR5Loader

    rho_max, h, d_rdw, d_reg = _rasterised_squares(UR5Loader().df_path, [*UR5_JOINTS, "wrist_1_joint"],
                                                   UR5_JOINTS[1:], ur5.kmin)
    assert rho_max == pytest.approx(ur5.rho_max, rel=1e-5)
    assert abs(ur5.rdw.edge - 2 * d_rdw * h) <= 2 * h
    assert abs(ur5.regular.edge - 2 * d_reg * h) <= 2 * h


@pytest.mark.slow
def test_panda_against_a_dense_forward_rasterisation():
    """The Panda's chain (joints 1, 2, 4; joint 3 frozen at 0; limited joints 2 and 4) the same way."""
    from example_robot_data.robots_loader import PandaLoader

    panda = analyze(chain_from_robot("panda"))
    names = ["panda_joint1", "panda_joint2", "panda_joint3", "panda_joint4", "panda_joint5"]
    rho_max, h, d_rdw, d_reg = _rasterised_squares(PandaLoader().df_path, names, ["panda_joint2", "panda_joint4"],
                                                   panda.kmin)
    assert rho_max == pytest.approx(panda.rho_max, rel=1e-4)
    assert abs(panda.rdw.edge - 2 * d_rdw * h) <= 2 * h
    assert abs(panda.regular.edge - 2 * d_reg * h) <= 2 * h



@pytest.mark.parametrize(("edit", "message"), [
    (lambda text: text.replace('lower="-6.283185307179586" upper="6.283185307179586"', 'lower="1" upper="-1"'),
     "lower < upper"),
    (lambda text: text.replace('<axis xyz="0.0 0.0 1.0"/>', '<axis xyz="0 0 0"/>'), "non-zero axis"),
    (lambda text: text[: len(text) // 2], "Pinocchio can read"),
])
def test_broken_urdfs_are_one_line_errors(tmp_path, edit, message):
    import subprocess
    import sys

    path = tmp_path / "broken.urdf"
    path.write_text(edit(urdf_string(preset("fig12-C"))))
    result = subprocess.run([sys.executable, "-m", "orthorobots", "analyze", "--urdf", str(path), "--joints",
                             "joint1,joint2,joint3", "--tip", "tip"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and message in result.stderr, result.stderr

import io
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy
from hypothesis import given, settings

from orthorobots import PRESETS, Design, InvalidParameter, InvariantError
from orthorobots.robot.kinematics import tip_position
from orthorobots.robot.model import build_model
from orthorobots.robot.urdf import JOINT_LIMIT, JOINT_NAMES, urdf_string

from .conftest import designs

ROOT = Path(__file__).resolve().parent.parent
CHECK_URDF = Path(sys.executable).parent / "check_urdf"


def test_output_is_deterministic():
    d = Design(d2=0.3, d3=1.1, r2=0.7, r3=0.2, d4=1.9)
    assert urdf_string(d) == urdf_string(Design(**d.as_dict()))


def test_committed_urdfs_match_the_generator():
    result = subprocess.run([sys.executable, str(ROOT / "scripts" / "generate_urdfs.py"), "--check"],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


@pytest.mark.slow
def test_check_mode_detects_drift(tmp_path):
    script = str(ROOT / "scripts" / "generate_urdfs.py")
    subprocess.run([sys.executable, script, "--dir", str(tmp_path)], check=True, capture_output=True)
    (tmp_path / "fig4-C.urdf").write_text("<robot/>")
    result = subprocess.run([sys.executable, script, "--check", "--dir", str(tmp_path)], capture_output=True, text=True)
    assert result.returncode == 1 and "fig4-C.urdf" in result.stderr


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_preset_urdfs_pass_check_urdf_and_yourdfpy(name, tmp_path):
    path = tmp_path / f"{name}.urdf"
    path.write_text(urdf_string(PRESETS[name]))
    assert CHECK_URDF.exists(), "check_urdf is installed with pin"
    result = subprocess.run([str(CHECK_URDF), str(path)], capture_output=True, text=True)
    assert result.returncode == 0 and "Successfully Parsed XML" in result.stdout, result.stdout + result.stderr
    robot = yourdfpy.URDF.load(str(path), load_meshes=False)
    assert robot.validate()


def test_pinocchio_model_structure():
    robot = build_model(PRESETS["fig12-H"])
    model = robot.model
    assert model.nq == model.nv == 3
    assert [model.names[i] for i in range(1, 4)] == list(JOINT_NAMES)
    np.testing.assert_allclose(model.lowerPositionLimit, -JOINT_LIMIT)
    np.testing.assert_allclose(model.upperPositionLimit, JOINT_LIMIT)
    assert model.frames[robot.tip_frame].name == "tip"
    assert len(robot.visual_model().geometryObjects) >= 6


@settings(max_examples=40)
@given(designs())
def test_yourdfpy_fk_matches_pinocchio_and_closed_form(design):
    """Three independent routes to the tip: yourdfpy's scene graph, Pinocchio, and the closed form."""
    robot = build_model(design)
    data = robot.model.createData()
    ydf = yourdfpy.URDF.load(io.BytesIO(urdf_string(design).encode("utf-8")), load_meshes=False)
    rng = np.random.default_rng(0)
    for q in rng.uniform(-np.pi, np.pi, (5, 3)):
        pin.framesForwardKinematics(robot.model, data, q)
        p_pin = data.oMf[robot.tip_frame].translation
        ydf.update_cfg(dict(zip(JOINT_NAMES, q, strict=True)))
        p_ydf = ydf.get_transform("tip", "base_link")[:3, 3]
        tol = 1e-10 * max(design.length_scale, 1.0)
        np.testing.assert_allclose(p_pin, p_ydf, atol=tol)
        np.testing.assert_allclose(p_pin, tip_position(design, q), atol=tol)


@pytest.mark.slow
@settings(max_examples=15)
@given(designs())
def test_random_designs_pass_check_urdf_and_yourdfpy(design):
    xml = urdf_string(design)
    robot = yourdfpy.URDF.load(io.BytesIO(xml.encode("utf-8")), load_meshes=False)
    assert robot.validate()
    result = subprocess.run([str(CHECK_URDF), "/dev/stdin"], input=xml, capture_output=True, text=True)
    assert result.returncode == 0 and "Successfully Parsed XML" in result.stdout, result.stderr
    assert build_model(design).model.nq == 3


def test_a_model_with_other_joints_is_an_invariant_error(monkeypatch):
    """build_model checks what Pinocchio built from the URDF: a generator that named the joints otherwise fails."""
    from orthorobots.robot import model as model_mod

    monkeypatch.setattr(model_mod, "urdf_string", lambda design: urdf_string(design).replace("joint1", "jointA"))
    with pytest.raises(InvariantError, match=r"has joints \['jointA', 'joint2', 'joint3'\] and nq=3; a model of "
                                             r"this package has joints \['joint1', 'joint2', 'joint3'\]"):
        build_model(PRESETS["fig4-C"])


@pytest.mark.parametrize("scale", [1e-150, 1e150, 1e199])
def test_extreme_scales_give_finite_valid_urdfs(tmp_path, scale):
    import shutil

    design = Design(r2=1.0 * scale, d4=1.5 * scale)
    text = urdf_string(design)
    assert not re.search(r'["\s](-?inf|nan)["\s]', text)
    model = pin.buildModelFromXML(text)
    assert model.nq == 3
    checker = shutil.which("check_urdf")
    if checker:
        path = tmp_path / "x.urdf"
        path.write_text(text)
        assert subprocess.run([checker, str(path)], capture_output=True).returncode == 0


@pytest.mark.parametrize("name", ["", "a\\x01b", "x" * 101, "two words", "<robot>"])
def test_bad_robot_names_are_refused(name):
    with pytest.raises(InvalidParameter, match=r"^name="):
        urdf_string(Design(d4=1.0, r2=1.0), name=name)

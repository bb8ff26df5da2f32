"""Scene loader: three 7-DOF Pandas in world coordinates, home shaft through the trocar."""

import numpy as np
import pinocchio as pin
import pytest

from footteleop.errors import ConfigError, RobotError
from footteleop.robot import load_pedal, load_scene


@pytest.fixture(scope="module")
def scene():
    return load_scene()


def test_three_arms_seven_dof(scene):
    assert [a.name for a in scene.arms] == ["foot", "left", "right"]
    assert [a.role for a in scene.arms] == ["foot", "hand", "hand"]
    for a in scene.arms:
        assert a.model.nq == 7 and a.model.nv == 7
        assert a.q_home.shape == a.q_min.shape == a.q_max.shape == a.v_max.shape == (7,)
        assert np.all(a.v_max > 0)
        assert np.all(a.q_home > a.q_min + 0.05) and np.all(a.q_home < a.q_max - 0.05)
    assert scene.arm("foot").role == "foot"
    with pytest.raises(RobotError):
        scene.arm("nope")


def test_base_is_baked_into_the_model(scene):
    for a in scene.arms:
        pin.framesForwardKinematics(a.model, a.data, a.q_home)
        link0 = a.data.oMf[a.model.getFrameId("panda_link0")]
        assert np.allclose(link0.translation, a.base.translation)
        assert np.allclose(link0.rotation, a.base.rotation)


def test_home_shaft_through_trocar_and_tip_inside_patient(scene):
    lo = scene.patient["center"] - scene.patient["size"] / 2
    hi = scene.patient["center"] + scene.patient["size"] / 2
    for a in scene.arms:
        M = a.tool_pose(a.q_home)
        d, tip = M.rotation[:, 2], M.translation
        w = a.trocar - tip
        assert np.linalg.norm(w - d * (w @ d)) < 1e-4           # < 0.1 mm
        assert a.rcm_error(a.q_home) < 1e-4
        assert -(w @ d) == pytest.approx(a.home_insertion, abs=1e-5)  # tip beyond the trocar
        assert np.all(tip > lo) and np.all(tip < hi)           # inside the patient box
        # the flange is outside the patient, on the other side of the trocar
        pin.framesForwardKinematics(a.model, a.data, a.q_home)
        assert a.data.oMf[a.flange_frame].translation[2] > hi[2]


def test_instrument_geometry_and_tip_frame(scene):
    for a in scene.arms:
        names = [g.name for g in a.visual_model.geometryObjects]
        assert f"{a.name}_instrument_shaft" in names and f"{a.name}_instrument_tip" in names
        tip = a.model.frames[a.tool_frame]
        fl = a.model.frames[a.flange_frame]
        off = fl.placement.actInv(tip.placement).translation
        assert np.allclose(off, [0, 0, a.mount_offset + a.shaft_length])
        gd = pin.GeometryData(a.visual_model)
        pin.updateGeometryPlacements(a.model, a.data, a.visual_model, gd, a.q_home)
        i = a.visual_model.getGeometryId(f"{a.name}_instrument_tip")
        assert np.allclose(gd.oMg[i].translation, a.tool_pose(a.q_home).translation)


def test_table_and_pedal(scene):
    assert scene.table["size"].shape == (3,) and scene.table["center"].shape == (3,)
    p = load_pedal()
    assert p.model.nq == 4 and tuple(p.model.names[1:]) == ("x", "y", "phi", "theta")
    assert np.allclose(p.base.translation, scene.pedal["base_xyz"])
    q = p.configuration([0.01, 0.0, 0.0, 0.1])
    pin.framesForwardKinematics(p.model, p.data, q)
    R = p.data.oMf[p.pedal_frame].rotation
    assert R[2, 1] > 0  # theta + = toe (+y) up
    assert np.allclose(p.configuration([1, 1, 1, 1]), p.q_max)


def test_bad_config_is_a_named_error(tmp_path):
    bad = tmp_path / "scene.toml"
    bad.write_text("[table]\nsize = [1, 2]\ncenter = [0, 0, 0]\n")
    with pytest.raises(ConfigError):
        load_scene(bad)
    far = tmp_path / "far.toml"
    from footteleop.paths import robot_file
    text = robot_file("scene.toml").read_text().replace("trocar = [0.10, 0.0, 0.95]", "trocar = [5.0, 0.0, 0.95]")
    far.write_text(text)
    with pytest.raises(RobotError):
        load_scene(far)

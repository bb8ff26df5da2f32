"""SceneViewer on a recording meshcat window (no server), and a headless-chromium render test
that checks from the pixels that the three arms are on screen where the camera says."""

from __future__ import annotations

import functools
import os
import threading

import meshcat
import numpy as np
import pixels
import pinocchio as pin
import pytest

from footteleop.viewer.scene import ARM_COLORS, ROOT, SceneViewer, pedal_transforms
from footteleop.viewer.state import ViewerState

CHROMIUM = "/usr/bin/chromium"


class RecordingWindow:
    """Stands in for meshcat's ViewerWindow: records (thread name, lowered command)."""

    def __init__(self):
        self.commands: list[tuple[str, dict]] = []

    def send(self, command):
        self.commands.append((threading.current_thread().name, command.lower()))

    def paths(self, kind: str) -> list[str]:
        return [c["path"] for _, c in self.commands if c["type"] == kind]


@functools.lru_cache(maxsize=1)
def demo_scene():
    from footteleop.robot import load_scene

    return load_scene()


@pytest.fixture()
def recorded():
    window = RecordingWindow()
    sv = SceneViewer(demo_scene(), meshcat.Visualizer(window=window))
    return sv, window


def test_each_arm_has_its_own_root_and_all_its_geometry(recorded):
    sv, window = recorded
    objects = window.paths("set_object")
    for arm in demo_scene().arms:
        root = f"/meshcat/{ROOT}/arms/{arm.name}/visuals/"
        mine = [p for p in objects if p.startswith(root)]
        assert len(mine) == len(arm.visual_model.geometryObjects)
        assert any("instrument_shaft" in p for p in mine)
    for part in ("table/top", "phantom", "pedal_model", "tips/commanded", "tips/actual",
                 "hud/x/on", "hud/clutch/off"):
        assert any(p.startswith(f"/meshcat/{ROOT}/{part}") for p in objects), part
    for arm in demo_scene().arms:
        assert f"/meshcat/{ROOT}/trocars/{arm.name}" in objects


def test_arm_meshes_are_tinted_with_the_arm_colour(recorded):
    sv, window = recorded
    for _, c in window.commands:
        if c["type"] != "set_object" or "/arms/" not in c["path"] or "instrument" in c["path"]:
            continue
        name = c["path"].split("/arms/")[1].split("/")[0]
        r, g, b, _ = ARM_COLORS[name]
        want = (int(r * 255) << 16) | (int(g * 255) << 8) | int(b * 255)
        assert c["object"]["materials"][0]["color"] == want


def test_update_sends_only_what_changed(recorded):
    sv, window = recorded
    st = sv.home_state()
    sv.update(st)
    window.commands.clear()
    sv.update(st)
    assert window.commands == []  # nothing moved: nothing sent
    arm = sv.arms[1]
    st.q[arm.name] = st.q[arm.name] + 0.1
    sv.update(st)
    moved = {p.split("/arms/")[1].split("/")[0] for p in window.paths("set_transform")}
    assert moved == {arm.name}


def test_modes_and_clutch_toggle_indicators(recorded):
    sv, window = recorded
    window.commands.clear()
    st = sv.home_state()
    st.modes = np.array([False, True, False, False])
    st.clutch = True
    sv.update(st)
    props = {(c["path"], c["value"]) for _, c in window.commands if c["type"] == "set_property"}
    assert (f"/meshcat/{ROOT}/hud/y/on", True) in props
    assert (f"/meshcat/{ROOT}/hud/y/off", False) in props
    assert (f"/meshcat/{ROOT}/hud/clutch/on", True) in props
    assert not any("/hud/x/" in p for p, _ in props)  # unchanged: not resent


def test_pedal_and_tips_follow_the_state(recorded):
    sv, window = recorded
    window.commands.clear()
    st = sv.home_state()
    st.pedal = np.array([0.01, -0.01, 0.1, 0.05])
    st.tip_commanded = np.array([0.1, 0.2, 0.9])
    st.tip_actual = np.array([0.1, 0.2, 0.95])
    sv.update(st)
    tr = {c["path"]: np.array(c["matrix"]).reshape(4, 4).T for _, c in window.commands
          if c["type"] == "set_transform"}
    assert np.allclose(tr[f"/meshcat/{ROOT}/tips/actual"][:3, 3], st.tip_actual)
    assert np.allclose(tr[f"/meshcat/{ROOT}/tips/commanded"][:3, 3], st.tip_commanded)
    # pedal: the pitching plate is placed by pinocchio at the model's FK for that pose
    pedal = sv._pedal
    q = pedal.configuration(st.pedal)
    data = pedal.model.createData()
    pin.forwardKinematics(pedal.model, data, q)
    plate = [p for p in tr if p.startswith(f"/meshcat/{ROOT}/pedal_model/visuals/pedal")]
    assert plate and np.allclose(tr[plate[0]][:3, :3], data.oMi[4].rotation, atol=1e-6)


def test_fallback_pedal_signs():
    frame, plate = pedal_transforms([0.01, 0.02, 0.1, 0.1])
    assert np.allclose(frame[:3, 3], [0.01, 0.02, 0])
    assert frame[1, 0] > 0  # phi+ turns x toward y: counter-clockwise from above
    toe = plate[:3, :3] @ [0, 1, 0]
    assert toe[2] > 0  # theta+ lifts the toe (y+ end)


def test_box_pedal_when_no_model():
    window = RecordingWindow()
    SceneViewer(demo_scene(), meshcat.Visualizer(window=window), pedal=None)
    assert f"/meshcat/{ROOT}/pedal/frame/plate" in window.paths("set_object")


def project(sv: SceneViewer, pts: np.ndarray, w: int, h: int) -> np.ndarray:
    """World points -> pixel (u, v) for meshcat's perspective camera as framed by ``sv``."""
    return pixels.project(sv.camera_position, sv.target, sv.camera_fov, pts, w, h)


def test_camera_frames_every_arm_joint_table_and_pedal(recorded):
    sv, _ = recorded
    pts = sv._points()
    px = project(sv, pts, 1280, 720)
    assert np.all((px >= 0) & (px <= [1280, 720])), "part of the scene is off screen"


def test_state_copy_is_deep():
    s = ViewerState(q={"a": np.zeros(7)}, pedal=np.zeros(4))
    c = s.copy()
    s.q["a"][0] = 1
    s.pedal[0] = 1
    assert c.q["a"][0] == 0 and c.pedal[0] == 0


@pytest.mark.browser
@pytest.mark.skipif(not os.access(CHROMIUM, os.X_OK), reason=f"{CHROMIUM} absent: "
                    "install Debian's chromium to run the headless render test")
def test_headless_render_shows_three_arms_where_the_camera_puts_them(tmp_path):
    import matplotlib.image as mpimg

    from footteleop.viewer import MeshcatServer
    from footteleop.viewer.screenshot import screenshot

    w, h = 960, 540
    with MeshcatServer() as server:
        sv = SceneViewer(demo_scene(), server.visualizer())
        shot = screenshot(server.web_url, tmp_path / "scene.png", timeout=300, size=(w, h))  # generous: a loaded host renders slowly
    img = mpimg.imread(shot.path)
    assert img.shape[:2] == (h, w)
    cls = pixels.hue_class(img)
    names = list(ARM_COLORS)
    counts = {n: int((cls == i).sum()) for i, n in enumerate(names)}
    assert all(c > 0.003 * w * h for c in counts.values()), counts  # each arm is on screen
    for arm in sv.arms:
        i = names.index(arm.name)
        data = arm.model.createData()
        pin.forwardKinematics(arm.model, data, arm.q_home)
        joints = np.array([m.translation for m in data.oMi[1:6]])
        hits = 0
        for u, v in project(sv, joints, w, h).astype(int):
            win = cls[max(v - 12, 0):v + 13, max(u - 12, 0):u + 13]
            hits += (win == i).mean() > 0.2
        assert hits >= 3, f"arm {arm.name}: its colour is not where its joints project"

"""The third-hand demo with its viewer: a headless-chromium screenshot checked from the pixels,
and Ctrl-C leaving no meshcat server behind."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from pixels import hue_class, project
import pinocchio as pin
import pytest

from footteleop.viewer import ARM_COLORS

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "demos" / "third_hand.py"
CHROMIUM = "/usr/bin/chromium"


@pytest.mark.browser
@pytest.mark.skipif(not os.access(CHROMIUM, os.X_OK), reason=f"{CHROMIUM} absent: install "
                    "Debian's chromium to run the demo's headless screenshot test")
def test_screenshot_shows_the_three_arms_where_they_are(tmp_path):
    import matplotlib.image as mpimg

    from footteleop.robot import load_scene

    png, rep = tmp_path / "demo.png", tmp_path / "report.json"
    p = subprocess.run([sys.executable, str(DEMO), "--replay", "subject09.csv", "--speed", "0",
                        "--duration", "4", "--screenshot", str(png), "--report", str(rep)],
                       cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr
    assert "Traceback" not in p.stderr
    assert "viewer at http://127.0.0.1:" in p.stdout
    r = json.loads(rep.read_text())
    v = r["viewer"]
    assert v["drawn"] > 0 and v["errors"] == 0
    img = mpimg.imread(png)
    h, w = img.shape[:2]
    cls = hue_class(img)
    names = list(ARM_COLORS)
    counts = {n: int((cls == i).sum()) for i, n in enumerate(names)}
    assert all(c > 0.003 * w * h for c in counts.values()), counts
    # each arm's colour lies where its joints project at the q the demo ended with
    scene = load_scene()
    for arm in scene.arms:
        i = names.index(arm.name)
        q = np.array(r["per_arm"][arm.name]["final_q"])
        assert not np.allclose(q, arm.q_home, atol=1e-3), f"{arm.name} never moved"
        data = arm.model.createData()
        pin.forwardKinematics(arm.model, data, q)
        joints = np.array([m.translation for m in data.oMi[1:6]])
        hits = 0
        for u, vv in project(v["camera_position"], v["camera_target"], v["camera_fov_deg"],
                             joints, w, h).astype(int):
            win = cls[max(vv - 12, 0):vv + 13, max(u - 12, 0):u + 13]
            hits += (win == i).mean() > 0.2
        assert hits >= 3, f"arm {arm.name}: its colour is not where its joints project"


def _serve_children(pid):
    """PIDs of meshcat server processes (footteleop.viewer._serve) whose parent is ``pid``."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            cmd = (d / "cmdline").read_bytes().replace(b"\0", b" ")
            ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        if ppid == pid and b"footteleop.viewer._serve" in cmd:
            out.append(int(d.name))
    return out


def _alive(pid):
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_ctrl_c_ends_cleanly_and_stops_the_meshcat_server(tmp_path):
    rep = tmp_path / "report.json"
    proc = subprocess.Popen([sys.executable, "-u", str(DEMO), "--replay", "subject09.csv",
                             "--speed", "1", "--report", str(rep)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        lines = []
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline:       # wait until the replay has started
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line)
            if "replaying" in line:
                break
        assert any("viewer at" in x for x in lines), (lines, proc.poll())
        servers = _serve_children(proc.pid)
        assert len(servers) == 1, servers
        time.sleep(1.0)                           # a second of real-time replay
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "Traceback" not in out
    assert "interrupted" in err
    assert not _alive(servers[0]), "the meshcat server outlived the demo"
    r = json.loads(rep.read_text())                # the partial report is still written
    assert r["interrupted"] is True and 0 < r["cycles"] < 400_000
    assert r["joint_limit_violations"] == 0

"""The README's Python API example runs as written; the public names and the teleoperator."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

import footteleop
from build_helpers import ROOT

README = ROOT / "README.md"


def readme_example() -> str:
    m = re.search(r"## Python API\n.*?```python\n(.*?)```", README.read_text(), re.S)
    assert m, "README.md has no ```python block under '## Python API'"
    return m.group(1)


@pytest.mark.slow
def test_readme_python_api_example_runs(tmp_path):
    p = subprocess.run([sys.executable, "-c", readme_example()], cwd=tmp_path,
                       capture_output=True, text=True, timeout=600,
                       env={**__import__("os").environ, "PYTHONPATH": str(ROOT)})
    assert p.returncode == 0, p.stderr
    live, offline = p.stdout.strip().splitlines()
    assert live.startswith("insertion ") and " mm, tip z " in live
    n = int(offline.split()[0])
    assert n == 4981                     # 50 Hz samples t0 .. t0 + 4.98 s at 1 kHz, both ends
    assert float(offline.split("RCM error max ")[1].split()[0]) < 0.5      # mm


def test_import_is_cheap_and_names_are_public():
    code = ("import sys, footteleop; heavy = [m for m in ('numpy', 'pinocchio', 'meshcat', "
            "'sklearn') if m in sys.modules]; print(heavy)")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       env={**__import__("os").environ, "PYTHONPATH": str(ROOT)}, timeout=120)
    assert p.stdout.strip() == "[]", p.stdout + p.stderr
    for name in footteleop.__all__:
        assert getattr(footteleop, name) is not None, name
    with pytest.raises(AttributeError):
        footteleop.no_such_name      # noqa: B018


def test_api_doc_lists_every_public_name():
    doc = (ROOT / "docs" / "api.md").read_text()
    missing = [n for n in footteleop.__all__ if n != "__version__" and f"`{n}" not in doc]
    assert not missing, f"docs/api.md does not list {missing}"
    from footteleop.teleoperator import ACTION_UNITS

    assert all(f"`{k}`" in doc for k in ACTION_UNITS), "docs/api.md: every action key + unit"


def test_teleoperator_lifecycle_and_units():
    from footteleop import FootTeleoperator, FootTeleoperatorConfig
    from footteleop.errors import InputError

    foot = FootTeleoperator(FootTeleoperatorConfig(input="replay:subject09.csv?rate=fast"))
    assert not foot.is_connected and not foot.is_calibrated
    with pytest.raises(InputError, match="not connected"):
        foot.get_action()
    foot.connect(calibrate=True)
    try:
        assert foot.is_connected and foot.is_calibrated and foot.f0.shape == (8,)
        with pytest.raises(InputError, match="already connected"):
            foot.connect()
        assert foot.engage()
        a = foot.get_action()
        keys = set(foot.action_features)
        assert set(a) == keys and "q.panda_joint1" in keys and "q.<joint>" not in keys
        axis = [a["tip.axis_x"], a["tip.axis_y"], a["tip.axis_z"]]
        assert abs(sum(v * v for v in axis) - 1) < 1e-9 and a["tip.axis_z"] < 0   # into the patient
        assert 0 < a["rcm.insertion"] < 0.38                                       # m, shaft
        assert isinstance(a["mode.x"], bool) and isinstance(a["clutch.reason"], str)
    finally:
        foot.disconnect()
    assert not foot.is_connected


def test_a_pause_holds_the_arm():
    """Not asking for actions for longer than max_pause holds the arm like an input loss."""
    import time

    from footteleop import FootTeleoperator, FootTeleoperatorConfig

    cfg = FootTeleoperatorConfig(input="replay:subject09.csv", max_pause=0.2)
    with FootTeleoperator(cfg) as foot:
        assert foot.engage()
        foot.get_action()
        time.sleep(0.4)
        a = foot.get_action()
        assert a["clutch.reason"] == "input_loss" and not a["clutch.engaged"]
        assert foot.report()["holds"]["input_loss"] == 1
        assert foot.engage()                      # the operator's word lifts it

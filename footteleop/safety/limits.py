"""Joint limits from the URDF file itself, read independently of Pinocchio and of the IK.

The IK works inside scaled copies (``velocity_scale`` x the velocity limits, ``position_margin``
inside the position limits, robots/scene.toml [ik]); a mistake there (a negative scale, a huge
margin) must not also blind the check of its output. So the monitor reads ``<limit lower=
upper= velocity=>`` of each named joint from the URDF XML directly.
"""

from __future__ import annotations

import math
import os
import stat
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import RobotError

#: A URDF larger than this is not a robot description (bounded reading).
MAX_URDF_BYTES = 16 << 20


@dataclass(frozen=True)
class JointLimits:
    """names (n,), lower, upper (n,) rad, velocity (n,) rad/s, source: the URDF path."""

    names: tuple
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    source: str


def arm_urdf(arm) -> Path:
    """The URDF file of ``arm`` (footteleop.robot.Arm): its own file for a URDF arm or a
    catalog robot shipped in robots/, else example-robot-data's file for that robot."""
    import re

    src = str(getattr(arm, "robot_source", "") or "")
    m = re.fullmatch(r"example-robot-data '(.+)'", src)
    if m is None:
        if src.startswith("robots/"):
            from ..paths import robots_dir

            return robots_dir() / src.removeprefix("robots/")
        if src and Path(src).is_file():
            return Path(src)
        return panda_urdf()
    try:
        from example_robot_data.robots_loader import ROBOTS, getModelPath
    except ImportError as exc:
        raise RobotError(f"example-robot-data missing ({exc}); pip install example-robot-data") from None
    from os.path import join

    L = ROBOTS[m.group(1)]
    rel = join(L.path, L.urdf_subpath, L.urdf_filename)
    try:
        return Path(join(getModelPath(rel), rel))
    except IOError as exc:
        raise RobotError(f"example-robot-data: {rel} not found ({exc})") from None


def panda_urdf() -> Path:
    """The Panda URDF that example-robot-data ships (the arms of the scene)."""
    try:
        from example_robot_data.robots_loader import PandaLoader, getModelPath
    except ImportError as exc:
        raise RobotError(f"example-robot-data missing ({exc}); pip install example-robot-data") from None
    from os.path import join

    # the path only, as PandaLoader computes it (constructing a loader builds the robot: ~1-8 s)
    rel = join(PandaLoader.path, PandaLoader.urdf_subpath, PandaLoader.urdf_filename)
    try:
        return Path(join(getModelPath(rel), rel))
    except IOError as exc:
        raise RobotError(f"example-robot-data: {rel} not found ({exc})") from None


def urdf_joint_limits(path, names) -> JointLimits:
    """Limits of the joints ``names`` (in that order) from the URDF at ``path``; RobotError when
    the file is not a regular file, too large, not XML, or a joint or limit is missing,
    non-finite or unordered."""
    path = Path(path)
    try:
        st = os.stat(path)
    except OSError as exc:
        raise RobotError(f"{path}: cannot read the URDF ({exc.strerror})") from None
    if not stat.S_ISREG(st.st_mode):
        raise RobotError(f"{path}: not a regular file (a URDF is expected)")
    if st.st_size > MAX_URDF_BYTES:
        raise RobotError(f"{path}: {st.st_size} bytes, larger than a URDF can be")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise RobotError(f"{path}: not valid URDF XML ({exc})") from None
    joints = {j.get("name"): j for j in root.iter("joint")}
    lo, hi, vel = [], [], []
    for n in names:
        j = joints.get(n)
        lim = None if j is None else j.find("limit")
        if lim is None:
            raise RobotError(f"{path}: joint {n!r} has no <limit> (or is missing)")
        try:
            a, b, v = (float(lim.get(k, "nan")) for k in ("lower", "upper", "velocity"))
        except ValueError:
            raise RobotError(f"{path}: joint {n!r}: <limit> values are not numbers") from None
        if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(v) and a < b and v > 0):
            raise RobotError(f"{path}: joint {n!r}: need finite lower < upper and velocity > 0, "
                             f"got {a}, {b}, {v}")
        lo.append(a)
        hi.append(b)
        vel.append(v)
    return JointLimits(tuple(names), np.array(lo), np.array(hi), np.array(vel), str(path))

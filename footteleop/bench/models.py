"""The arm the benchmarks run on: the scene's foot arm (footteleop.robot.load_scene()).

``bench_arm()`` returns a small record (model, data, q_home, tool frame id/name, the Arm) so the
floor, IK and peer benchmarks all use the same model and start.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin


@dataclass
class BenchArm:
    model: pin.Model
    data: pin.Data
    q_home: np.ndarray
    frame_id: int
    frame: str
    source: str
    arm: object     # footteleop.robot.Arm
    scene: object   # footteleop.robot.Scene


def bench_arm(role: str = "foot") -> BenchArm:
    """The scene's first arm with ``role`` (default the foot-driven arm), in world coordinates."""
    from footteleop.robot import load_scene

    scene = load_scene()
    arm = next(a for a in scene.arms if a.role == role)
    fid = arm.tool_frame
    return BenchArm(arm.model, arm.model.createData(), np.array(arm.q_home, float), fid,
                    arm.model.frames[fid].name,
                    f"scene arm {arm.name!r} ({arm.robot}, {arm.model.nq} DOF, instrument tip)",
                    arm, scene)

"""The arm the benchmarks run on: footteleop.robot's scene arm if present, else a reduced Panda.

``bench_arm()`` returns a small record (model, data, q_home, tool frame id/name, source) so the
floor, IK and peer benchmarks all use the same model and start.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin


class Unavailable(Exception):
    """A stage the benchmark needs is not (yet) importable; the row reads 'n/a (<reason>)'."""


@dataclass
class BenchArm:
    model: pin.Model
    data: pin.Data
    q_home: np.ndarray
    frame_id: int
    frame: str
    source: str
    arm: object = None  # the footteleop.robot Arm when it came from the scene


def reduced_panda(frame: str = "panda_hand_tcp") -> BenchArm:
    """example_robot_data's Panda with both finger joints locked: 7 DOF, tool frame at the TCP."""
    import example_robot_data as erd

    robot = erd.load("panda")
    model = robot.model
    lock = [model.getJointId(n) for n in ("panda_finger_joint1", "panda_finger_joint2")]
    reduced = pin.buildReducedModel(model, lock, robot.q0)
    q_home = np.array(robot.q0[:7], dtype=float)
    return BenchArm(reduced, reduced.createData(), q_home, reduced.getFrameId(frame), frame,
                    "example_robot_data panda, fingers locked (7 DOF)")


def scene_arms():
    """The three Arms of footteleop.robot.load_scene(), or Unavailable."""
    try:
        from footteleop.robot import load_scene
    except ImportError as exc:
        raise Unavailable(f"footteleop.robot not available ({exc})") from None
    scene = load_scene()
    arms = list(getattr(scene, "arms", scene))
    if isinstance(getattr(scene, "arms", None), dict):
        arms = list(scene.arms.values())
    return scene, arms


def bench_arm() -> BenchArm:
    """The foot-driven arm from the scene when footteleop.robot exists, else reduced_panda()."""
    try:
        _, arms = scene_arms()
    except Unavailable:
        return reduced_panda()
    arm = arms[0]
    model = arm.model
    frame = arm.tool_frame
    fid = frame if isinstance(frame, int) else model.getFrameId(frame)
    name = model.frames[fid].name
    return BenchArm(model, model.createData(), np.array(arm.q_home, float), fid, name,
                    f"footteleop.robot scene arm {getattr(arm, 'name', 0)!s}", arm)

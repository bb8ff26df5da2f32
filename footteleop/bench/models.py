"""The arm the benchmarks run on: the scene's foot arm (footteleop.robot.load_scene()).

``bench_arm()`` returns a small record (model, data, q_home, tool frame id/name, the Arm) so the
floor, IK and peer benchmarks all use the same model and start.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .inputs import DT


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


def rcm_targets(ik, n: int, dt: float = DT) -> list[pin.SE3]:
    """Tool-tip SE(3) targets of a smooth RCM trajectory about the trocar (synthetic).

    r(t) = r_home + (0.25 sin, 0.15 sin, 0.03 sin, 0.8 sin) of (0.5, 0.35, 0.4, 0.3) Hz
    (rad, rad, m, rad): pan, tilt, insertion and roll all moving, as while suturing. Each target
    is the full pose implied by r (``RcmIK.target``), so both solvers get the same frame task.
    """
    r0 = ik.home_rcm()
    amp = np.array([0.25, 0.15, 0.03, 0.8])
    freq = np.array([0.5, 0.35, 0.4, 0.3])
    out = []
    for k in range(n):
        r = r0 + amp * np.sin(2 * np.pi * freq * k * dt)
        R, t = ik.target(r)
        out.append(pin.SE3(np.array(R), np.array(t)))
    return out

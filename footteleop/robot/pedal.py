"""The foot pedal (robots/foot_pedal.urdf) as a Pinocchio model, for display.

Joints in order (x, y, phi, theta): prismatic x (m, + right), prismatic y (m, + forward),
revolute phi about z (rad, + counter-clockwise from above), revolute theta about x (rad, + toe up),
the sign conventions of docs/architecture.md. The base placement from ``[pedal]`` in the scene
TOML is baked into the model, so frame placements are world coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import RobotError
from ..paths import robot_file

JOINTS = ("x", "y", "phi", "theta")


@dataclass
class Pedal:
    model: pin.Model               # 4 DOF: x, y, phi, theta
    data: pin.Data
    visual_model: pin.GeometryModel
    base: pin.SE3                  # world placement of the base plate
    pedal_frame: int               # frame id of the pitching pedal
    q_min: np.ndarray
    q_max: np.ndarray

    def configuration(self, pose) -> np.ndarray:
        """(x, y, phi, theta) (m, m, rad, rad) -> q (4,), clipped to the joint limits."""
        return np.clip(np.asarray(pose, float), self.q_min, self.q_max)


def load_pedal(path: str | Path | None = None, base: pin.SE3 | None = None) -> Pedal:
    """Load the pedal URDF; ``base`` defaults to the scene's [pedal] placement (robots/scene.toml)."""
    if path is None or base is None:
        from .scene import load_toml, placement  # noqa: PLC0415 - avoids building the arms

        from ..schemas import SCENE

        raw = load_toml(robot_file("scene.toml"), SCENE).get("pedal", {})
        if path is None:
            path = raw.get("urdf", "foot_pedal.urdf")
        if base is None:
            base = placement(np.asarray(raw.get("base_xyz", [0, 0, 0]), float),
                             np.deg2rad(np.asarray(raw.get("base_rpy", [0, 0, 0]), float)))
    urdf = robot_file(str(path))
    try:
        model = pin.buildModelFromUrdf(str(urdf))
        visual = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.VISUAL)
    except Exception as exc:  # noqa: BLE001
        raise RobotError(f"{urdf}: cannot build the pedal model ({exc}); check the URDF") from None
    names = tuple(model.names[1:])
    if names != JOINTS:
        raise RobotError(f"{urdf}: pedal joints must be {JOINTS} in order, got {names}")
    model.jointPlacements[1] = base * model.jointPlacements[1]
    for f in model.frames:
        if f.parentJoint == 0 and f.name != "universe":
            f.placement = base * f.placement
    for go in visual.geometryObjects:
        if go.parentJoint == 0:
            go.placement = base * go.placement
    return Pedal(model=model, data=model.createData(), visual_model=visual, base=base,
                 pedal_frame=model.getFrameId("pedal"),
                 q_min=model.lowerPositionLimit.copy(), q_max=model.upperPositionLimit.copy())

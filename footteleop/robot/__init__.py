"""The robot scene: three arms (Franka Pandas as shipped; any robot of footteleop.robot.catalog
or a URDF per arm) around a patient table, and the foot pedal.

``load_scene()`` reads ``robots/scene.toml``; see docs/teleop-ik.md for the layout and the
conventions (world frame z up, SI units, the instrument tip frame's z axis along the shaft).
"""

from .scene import Arm, Scene, load_scene
from .pedal import Pedal, load_pedal

__all__ = ["Arm", "Scene", "load_scene", "Pedal", "load_pedal"]

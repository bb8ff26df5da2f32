"""Differential IK of an instrument arm about a remote centre of motion (the trocar).

``rcm`` holds the 4 RCM coordinates r = (pan, tilt, insertion, roll) and their map to the tool
pose; ``solver`` holds ``RcmIK``, the 1 kHz damped least-squares step. See docs/teleop-ik.md.
"""

from .rcm import RcmFrame, pose_to_rcm, rcm_to_pose
from .solver import IKResult, IKRun, RcmIK

__all__ = ["RcmFrame", "rcm_to_pose", "pose_to_rcm", "RcmIK", "IKResult", "IKRun"]

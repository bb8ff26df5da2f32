"""Ruckig smoothing of the RCM coordinates (pan, tilt, insertion, roll); see docs/teleop-ik.md."""

from .smoother import Smoother, SmootherRun, smoother_from_config

__all__ = ["Smoother", "SmootherRun", "smoother_from_config"]

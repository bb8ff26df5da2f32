"""Device model of the 4-DOF foot interface (Huang et al. 2020, sections III-IV).

``FootInterface.default()`` loads robots/foot_interface.toml; see docs/device.md.
"""

from .config import DeviceConfig
from .fast import ModesScratch
from .interface import FootInterface
from .modes import ModeState

__all__ = ["DeviceConfig", "FootInterface", "ModeState", "ModesScratch"]

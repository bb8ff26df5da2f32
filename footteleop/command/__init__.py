"""Foot command law: hybrid position/rate control per RCM coordinate, clutch, deadman, guard.

Data flow of one control cycle (docs/teleop.md)::

    raw forces --SampleGuard--> (valid) --signal, mapping--> m (4,), device.modes -> excess, iso
    m --Deadband--> u --HybridLaw--> r target (pan, tilt, insertion, roll)
    Deadman (foot off), Clutch (engage/disengage, watchdog, fault) decide hold / latch.
"""

from .clutch import HOLD_REASONS, Clutch
from .command import Command, CommandOutput
from .config import COORDINATES, FOOT_DOFS, AxisConfig, CommandConfig, load_command_config
from .deadband import Deadband
from .deadman import Deadman
from .guard import REASONS as FAULT_REASONS
from .guard import SampleGuard
from .law import HybridLaw

__all__ = [
    "AxisConfig", "COORDINATES", "Clutch", "Command", "CommandConfig", "CommandOutput",
    "Deadband", "Deadman", "FAULT_REASONS", "FOOT_DOFS", "HOLD_REASONS", "HybridLaw",
    "SampleGuard", "load_command_config",
]

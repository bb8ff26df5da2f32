"""The live loop (compatibility module): its parts live in short modules of footteleop.teleop.

- :mod:`.loop`: :class:`LiveConfig`, :class:`LiveLoop` (one iteration: docs/live.md)
- :mod:`.recorder`: :class:`LiveRecorder`
- :mod:`.keys`: :class:`KeyReader`
- :mod:`.ring`: :class:`Ring`, ``LATENCY_RING``
- :mod:`.model_choice`: :func:`guess_input_rate`, :func:`theoretical_kinematic`,
  :func:`model_for_input`

Every public name stays importable from here.
"""

from __future__ import annotations

from .keys import KeyReader
from .loop import LiveConfig, LiveLoop, _stderr
from .model_choice import guess_input_rate, model_for_input, theoretical_kinematic
from .recorder import LiveRecorder
from .ring import LATENCY_RING, Ring, _pct_us

__all__ = ["KeyReader", "LATENCY_RING", "LiveConfig", "LiveLoop", "LiveRecorder", "Ring",
           "guess_input_rate", "model_for_input", "theoretical_kinematic"]

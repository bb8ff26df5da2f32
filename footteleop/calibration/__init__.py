"""The guided calibration session of the paper (section V-A): cue plan, movement detection and
labels, recording, subject-model fit. The CLI is ``footteleop calibrate`` (commands/calibrate.py);
this package holds the logic so tests and other front ends can drive it. See docs/live.md.
"""

from .run import ProgressDisplay, run_session
from .schedule import DIRECTION_NAMES, Timing, cue_plan, plan_duration
from .session import (CalibrationError, CalibrationSession, Cue, DetectorConfig,
                      MovementDetector, decimate, fit_session)

__all__ = ["CalibrationError", "CalibrationSession", "Cue", "DIRECTION_NAMES", "DetectorConfig",
           "MovementDetector", "ProgressDisplay", "Timing", "cue_plan", "decimate",
           "fit_session", "plan_duration", "run_session"]

"""Named exceptions.

Every user-facing error carries a one-line message that says what went wrong, where, and what
to do. The CLI prints ``footteleop: error: <message>`` and exits non-zero; no traceback is shown
for these.
"""


class FootTeleopError(Exception):
    """Base class of every error footteleop raises on purpose."""


class ConfigError(FootTeleopError):
    """A configuration file (TOML in robots/) is missing, malformed or inconsistent."""


class KinematicsError(FootTeleopError):
    """No pose produces these guide lengths, or a pose lies outside the device's workspace."""


class ForceError(FootTeleopError):
    """Load-cell forces that are NaN/inf, of the wrong shape, sign or magnitude."""


class RecordingError(FootTeleopError):
    """A recording file is absent, empty or malformed (message names file, line and fault)."""


class ModelError(FootTeleopError):
    """A subject model (mapping) file is malformed, or a mapping is unknown or unfitted."""


class InputError(FootTeleopError):
    """A live input source could not be opened, or its URI is malformed."""


class RobotError(FootTeleopError):
    """A robot or scene description could not be loaded or is inconsistent."""


class SignalError(ForceError):
    """Signal conditioning cannot proceed: wrong shapes, no rest window, constant channel."""


class MetricError(FootTeleopError, ValueError):
    """A metric got inputs it cannot score (shape, too few samples, unknown code)."""


class DirectionError(FootTeleopError, ValueError):
    """A direction code, DOF name or block name that the protocol does not define."""


class ViewerError(FootTeleopError):
    """The meshcat server could not be started, reached or stopped."""


class BrowserError(ViewerError):
    """Headless chromium is absent, failed to start, or timed out rendering a page."""


class CalibrationError(FootTeleopError):
    """The calibration session could not complete (stream ended, stalled, or too few movements)."""


class OutputError(FootTeleopError):
    """An output path (--json, --report, --record, --figures, --out) cannot be written: a folder,
    a FIFO, a missing or read-only parent, a full disk."""

"""Shared error class of footteleop.metrics."""

from ..errors import FootTeleopError


class MetricError(FootTeleopError, ValueError):
    """A metric got inputs it cannot score (shape, too few samples, unknown code).

    Local to footteleop.metrics until the lead moves it to footteleop/errors.py.
    """

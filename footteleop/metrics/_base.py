"""Shared error class of footteleop.metrics (defined in footteleop.errors)."""

from ..errors import MetricError  # noqa: F401  (re-exported)

"""Metrics of the paper: smoothness (SPARC, LDLJ), foot-path error (V-B), direction
identification accuracy (VI). See docs/metrics.md."""

from ._base import MetricError
from .accuracy import (
    apply_zero_band, direction_accuracy, direction_accuracy_by_code, direction_flags,
)
from .foot_point import D_REF, S_PHI, foot_point
from .path_error import foot_path_error, path_errors
from .smoothness import ldlj, sparc

__all__ = [
    "MetricError", "sparc", "ldlj", "foot_point", "D_REF", "S_PHI", "foot_path_error",
    "path_errors", "apply_zero_band", "direction_accuracy", "direction_accuracy_by_code",
    "direction_flags",
]

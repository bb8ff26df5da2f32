"""Viewer errors (defined in footteleop.errors, re-exported here)."""

from ..errors import BrowserError, ViewerError  # noqa: F401

"""Viewer errors (subclasses of :class:`footteleop.errors.FootTeleopError`).

Kept here until the lead moves them into ``footteleop/errors.py`` (not this package's file).
"""

from ..errors import FootTeleopError


class ViewerError(FootTeleopError):
    """The meshcat server could not be started, reached or stopped."""


class BrowserError(ViewerError):
    """Headless chromium is absent, failed to start, or timed out rendering a page."""

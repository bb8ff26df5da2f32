"""Meshcat viewer: a 127.0.0.1 server, the three-arm scene, an off-loop publisher thread and
headless-chromium screenshots. See docs/viewer.md."""

from .errors import BrowserError, ViewerError
from .server import MeshcatServer

__all__ = ["BrowserError", "MeshcatServer", "ViewerError"]

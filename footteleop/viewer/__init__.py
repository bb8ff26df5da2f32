"""Meshcat viewer: a 127.0.0.1 server, the three-arm scene, a viewer process fed through shared
memory (or an off-loop publisher thread) and headless-chromium screenshots. See docs/viewer.md."""

from .errors import BrowserError, ViewerError
from .scene import ARM_COLORS, SceneViewer
from .screenshot import Screenshot, screenshot
from .process import ViewerProcess
from .server import MeshcatServer
from .state import ViewerState
from .thread import ViewerThread

__all__ = ["ARM_COLORS", "BrowserError", "MeshcatServer", "SceneViewer", "Screenshot",
           "ViewerError", "ViewerProcess", "ViewerState", "ViewerThread", "screenshot"]

"""Viewers for the viewer-process tests, built in the spawned child (importable, picklable)."""

from __future__ import annotations

import os
import time


class _Fake:
    def __init__(self, mode: str):
        self.mode = mode
        self.camera_position, self.target, self.camera_fov = (1.0, 2.0, 3.0), (0.0, 0.0, 0.5), 75.0

    def update(self, state):
        if self.mode == "stuck" and state.t >= 1.0:
            time.sleep(3600)                 # a meshcat server that never answers
        if self.mode == "fail" and state.t >= 1.0:
            raise ConnectionError("meshcat server gone")
        if self.mode == "die" and state.t >= 1.0:
            os._exit(3)


def make(mode: str = "ok"):
    if mode == "broken":
        raise RuntimeError("no meshcat here")
    return _Fake(mode)

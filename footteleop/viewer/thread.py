"""Keep meshcat off the control loop: a latest-value slot and a drawing thread at <= 60 Hz.

The loop calls :meth:`ViewerThread.publish` once per cycle. ``publish`` copies the snapshot
(a dozen arrays of <= 7 numbers), swaps it into a single slot under a lock that is only ever
held for that swap, and sets an event: O(1), no I/O, no meshcat call, and it never waits for
the viewer. The thread wakes on the event, waits until one period has passed since its
previous draw, takes the newest snapshot (older ones are dropped, never queued) and calls
``SceneViewer.update``. A slow or dead meshcat server therefore costs frames, not loop time.

Residual coupling: the drawing thread runs Python (pinocchio kinematics, msgpack, zmq) and so
competes for the GIL; ``SceneViewer.update`` sends only what changed to keep that small. The
benchmark measures the loop's timing with the viewer on.
"""

from __future__ import annotations

import collections
import threading
import time

from .errors import ViewerError
from .state import ViewerState

MAX_RATE_HZ = 60.0


class ViewerThread:
    """Draw the newest published snapshot at most ``rate_hz`` times per second.

    Args:
        scene_viewer: anything with ``update(ViewerState)`` (a :class:`SceneViewer`).
        rate_hz: drawing rate cap, (0, 60] Hz.
        on_error: called with the exception when an update fails (default: keep the last one
            in ``last_error`` and try to reconnect the meshcat socket); the thread keeps going.
    """

    def __init__(self, scene_viewer, rate_hz: float = 30.0, *, on_error=None,
                 name: str = "footteleop-viewer", history: int = 2000):
        rate_hz = float(rate_hz)
        if not 0.0 < rate_hz <= MAX_RATE_HZ:
            raise ViewerError(f"viewer rate_hz={rate_hz:g} is outside (0, {MAX_RATE_HZ:g}] Hz; "
                              "pick a rate a browser can show (30 is plenty)")
        self.viewer = scene_viewer
        self.period = 1.0 / rate_hz
        self.on_error = on_error
        self._slot: ViewerState | None = None
        self._lock = threading.Lock()
        self._fresh = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        #: monotonic start times of the last ``history`` draws (s)
        self.draw_times: collections.deque[float] = collections.deque(maxlen=history)
        self.published = 0
        self.drawn = 0
        self.errors = 0
        self.last_error: BaseException | None = None
        self.last_drawn: ViewerState | None = None

    # -- control-loop side ----------------------------------------------------------------
    def publish(self, snapshot: ViewerState) -> None:
        """Offer the loop's latest state. O(1), never blocks on the viewer, no meshcat I/O."""
        snap = snapshot.copy()
        with self._lock:  # held only for this swap, by either side
            self._slot = snap
            self.published += 1
        self._fresh.set()

    # -- lifetime -------------------------------------------------------------------------
    def start(self) -> "ViewerThread":
        self._thread.start()
        return self

    def stop(self, timeout: float = 2.0) -> None:
        self._stop.set()
        self._fresh.set()
        if self._thread.is_alive():
            self._thread.join(timeout)

    def __enter__(self) -> "ViewerThread":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    @property
    def dropped(self) -> int:
        """Snapshots replaced before they were drawn (by design at loop rate > draw rate)."""
        return self.published - self.drawn - (1 if self._slot is not None else 0)

    # -- viewer side ----------------------------------------------------------------------
    def _take(self) -> ViewerState | None:
        with self._lock:
            snap, self._slot = self._slot, None
            self._fresh.clear()
        return snap

    def _run(self) -> None:
        next_draw = time.monotonic()
        while not self._stop.is_set():
            self._fresh.wait()
            if self._stop.is_set():
                break
            wait = next_draw - time.monotonic()
            if wait > 0 and self._stop.wait(wait):  # sleeps never end early: rate <= cap
                break
            snap = self._take()
            if snap is None:
                continue
            start = time.monotonic()
            self.draw_times.append(start)
            next_draw = start + self.period
            try:
                self.viewer.update(snap)
                self.drawn += 1
                self.last_drawn = snap
            except Exception as exc:  # noqa: BLE001 - the viewer must never take the loop down
                self.errors += 1
                self.last_error = exc
                if self.on_error is not None:
                    self.on_error(exc)
                else:
                    self._reconnect()

    def _reconnect(self) -> None:
        vis = getattr(self.viewer, "vis", None)
        if vis is None or not hasattr(vis, "window"):
            return
        from .server import reconnect

        try:
            reconnect(vis, timeout=2.0)
        except Exception:  # noqa: BLE001
            pass

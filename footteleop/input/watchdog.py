"""Stream watchdog: hold the robot when valid samples stop; re-engage only on the operator's word.

Independent of the transport: feed it the host time of every *valid* sample, ask it with the
current host time. States::

    held (start) --feed--> held + ready_to_reengage --reengage()--> running
    running --no valid sample for > timeout--> held (trips += 1)

A stream that comes back after a trip only sets ``ready_to_reengage``; the hold stays until an
explicit :meth:`reengage` (the operator re-engaging the clutch), so motion never resumes by
itself. The watchdog starts held: the first engagement is a re-engagement too.
"""

from __future__ import annotations

import time


class Watchdog:
    """Trips when no valid sample arrived for ``timeout`` s (default 50 ms = 50 samples at 1 kHz).

    ``clock`` is the host clock (``time.perf_counter``, the one ``Sample.t_host`` uses); tests
    pass a fake one. ``trips`` counts running -> held transitions.
    """

    def __init__(self, timeout: float = 0.050, clock=time.perf_counter):
        if not timeout > 0:
            raise ValueError(f"watchdog timeout must be > 0 s, got {timeout}")
        self.timeout = float(timeout)
        self.clock = clock
        self.trips = 0
        self._last: float | None = None
        self._held = True

    def feed(self, t_host: float | None = None) -> None:
        """A valid sample was received at host time ``t_host`` (s; default: now)."""
        t = self.clock() if t_host is None else float(t_host)
        self.check(t)            # a gap nobody checked during still trips, before the update
        self._last = t

    def fresh(self, now: float | None = None) -> bool:
        """A valid sample arrived within the last ``timeout`` s."""
        if self._last is None:
            return False
        now = self.clock() if now is None else now
        return now - self._last <= self.timeout

    def check(self, now: float | None = None) -> bool:
        """Update and return the hold state at host time ``now``; call it every control cycle."""
        if not self._held and not self.fresh(now):
            self._held = True
            self.trips += 1
        return self._held

    @property
    def tripped(self) -> bool:
        """Holding: the stream stopped (or never started) and no re-engagement since."""
        return self.check()

    @property
    def ready_to_reengage(self) -> bool:
        """Held, but valid samples are arriving again: the operator may re-engage."""
        now = self.clock()
        return self.check(now) and self.fresh(now)

    def reengage(self) -> bool:
        """The operator re-engages: clear the hold if the stream is fresh. Returns True when
        running; False (still held) when there is no fresh stream to re-engage on."""
        now = self.clock()
        if self.check(now) and self.fresh(now):
            self._held = False
        return not self._held

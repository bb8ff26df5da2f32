"""Exact loop pacing on ``time.perf_counter`` (in the style of loop-rate-limiters).

Deadlines are kept on an absolute grid, ``next += period``, so errors never accumulate: a late
wake-up is followed by a shorter wait. Each wait sleeps coarsely (the OS overshoots by ~0.1 ms
or more) up to ``spin`` s before the deadline, then busy-waits the rest, yielding the GIL.
"""

from __future__ import annotations

import time


def sleep_until(deadline: float, spin: float = 0.0005) -> None:
    """Return at ``deadline`` (perf_counter s): coarse sleep, then spin the last ``spin`` s."""
    remaining = deadline - time.perf_counter()
    if remaining > spin:
        time.sleep(remaining - spin)
    while time.perf_counter() < deadline:
        time.sleep(0)   # releases the GIL: a reader thread in the same process keeps running


class RateLimiter:
    """Call :meth:`sleep` once per loop iteration to run at ``frequency`` Hz.

    If the loop falls more than ``max_lag`` s behind (e.g. the process was descheduled), the
    grid is restarted from now instead of bursting to catch up; ``slips`` counts those events.
    """

    def __init__(self, frequency: float, spin: float = 0.0005, max_lag: float = 0.1):
        if not frequency > 0:
            raise ValueError(f"rate must be > 0 Hz, got {frequency}")
        self.period = 1.0 / frequency
        self.spin = spin
        self.max_lag = max_lag
        self.slips = 0
        self.next = time.perf_counter() + self.period

    def sleep(self) -> None:
        now = time.perf_counter()
        if now - self.next > self.max_lag:
            self.slips += 1
            self.next = now
        else:
            sleep_until(self.next, self.spin)
        self.next += self.period

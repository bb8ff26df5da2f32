"""An exact rate limiter on ``time.perf_counter`` (in the style of loop-rate-limiters).

Deadlines are ``t0 + k * period`` exactly (next deadline += period, no drift from the loop body).
``sleep()`` sleeps coarsely with ``time.sleep`` until ``spin`` seconds before the deadline, then
busy-waits the rest, because the OS sleep overshoots by 50-100 us. If the loop falls more than a
whole period behind, it re-anchors on now (counted in ``overruns``) instead of bursting to catch up.

This is generic (no bench-specific state); it could move to a shared place (e.g. a future
``footteleop.teleop.rate``) for the live loop.
"""

from __future__ import annotations

import time


class RateLimiter:
    """Pace a loop at ``frequency`` Hz.

    >>> rate = RateLimiter(1000.0)
    >>> for _ in range(3):
    ...     rate.sleep()
    """

    def __init__(self, frequency: float, spin: float = 3e-4, clock=time.perf_counter):
        if not frequency > 0:
            raise ValueError(f"RateLimiter: frequency must be > 0 Hz, got {frequency}")
        self.period = 1.0 / float(frequency)
        self.spin = float(spin)
        self._clock = clock
        self._next = clock() + self.period
        self.overruns = 0
        self.slack = 0.0  # s left before the last deadline when sleep() was called (< 0: late)

    @property
    def next_deadline(self) -> float:
        return self._next

    def sleep(self) -> float:
        """Wait for the next deadline; return it (perf_counter seconds)."""
        clock = self._clock
        now = clock()
        self.slack = self._next - now
        if self.slack < -self.period:
            self.overruns += 1
            self._next = now  # re-anchor: do not burst through the missed deadlines
        else:
            coarse = self.slack - self.spin
            if coarse > 0:
                time.sleep(coarse)
            while clock() < self._next:
                pass
        deadline = self._next
        self._next += self.period
        return deadline

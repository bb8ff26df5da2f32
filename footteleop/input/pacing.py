"""Exact loop pacing on ``time.perf_counter`` (in the style of loop-rate-limiters).

One limiter serves the emulator, the replay source and the benchmarks. Deadlines are kept on an
absolute grid, ``t0 + k * period`` (``next += period``), so the loop body's cost never
accumulates: a late wake-up is followed by a shorter wait. Each wait sleeps coarsely (the OS
overshoots by 50-100 us or more) up to ``spin`` s before the deadline, then busy-waits the rest
with ``time.sleep(0)``, which releases the GIL so a reader thread in the same process keeps
running. A loop more than ``max_lag`` behind re-anchors on now (counted in ``overruns``) instead
of bursting through the missed deadlines.
"""

from __future__ import annotations

import time


def sleep_until(deadline: float, spin: float = 0.0005, clock=time.perf_counter,
                yield_gil: bool = True) -> None:
    """Return at ``deadline`` (clock s): coarse sleep, then spin the last ``spin`` s.

    yield_gil: spin with ``time.sleep(0)`` (lets other threads run) or with a pure busy loop
    (for a loop that owns its core: each ``sleep(0)`` is a syscall that can lose the core).
    """
    remaining = deadline - clock()
    if remaining > spin:
        time.sleep(remaining - spin)
    if yield_gil:
        while clock() < deadline:
            time.sleep(0)
    else:
        while clock() < deadline:
            pass


class RateLimiter:
    """Call :meth:`sleep` once per loop iteration to run at ``frequency`` Hz.

    >>> rate = RateLimiter(1000.0)
    >>> for _ in range(3):
    ...     _ = rate.sleep()

    max_lag: s behind the grid before it re-anchors (default one period); yield_gil: see
    :func:`sleep_until`.
    """

    def __init__(self, frequency: float, spin: float = 0.0005, max_lag: float | None = None,
                 clock=time.perf_counter, yield_gil: bool = True):
        if not frequency > 0:
            raise ValueError(f"RateLimiter: frequency must be > 0 Hz, got {frequency}")
        self.period = 1.0 / float(frequency)
        self.spin = float(spin)
        self.max_lag = self.period if max_lag is None else float(max_lag)
        self._clock = clock
        self.yield_gil = yield_gil
        self._next = clock() + self.period
        self.overruns = 0
        self.slack = 0.0  # s left before the last deadline when sleep() was called (< 0: late)

    @property
    def next_deadline(self) -> float:
        return self._next

    def start_at(self, deadline: float) -> None:
        """Put the grid's next deadline at ``deadline`` (clock s)."""
        self._next = float(deadline)

    @property
    def slips(self) -> int:
        """Alias of ``overruns`` (the emulator's name for them)."""
        return self.overruns

    def sleep(self) -> float:
        """Wait for the next deadline; return it (clock seconds)."""
        now = self._clock()
        self.slack = self._next - now
        if -self.slack > self.max_lag:
            self.overruns += 1
            self._next = now  # re-anchor: do not burst through the missed deadlines
        else:
            sleep_until(self._next, self.spin, self._clock, self.yield_gil)
        deadline = self._next
        self._next += self.period
        return deadline

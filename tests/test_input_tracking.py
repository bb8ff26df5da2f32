"""Sequence tracking (loss, duplicates, reordering, wrap-around, restarts) and the watchdog."""

import numpy as np
import pytest

from footteleop.input import InputStats, SequenceTracker, Watchdog
from footteleop.input.base import Frame

F = np.full(8, 5.6)


def run(seqs, t_us=None):
    stats = InputStats()
    tr = SequenceTracker(stats)
    t_us = [1000 * (s % 2**22) for s in seqs] if t_us is None else t_us
    out = [tr.accept(Frame(s % 2**32, t % 2**32, F), 0.0) for s, t in zip(seqs, t_us)]
    return [s for s in out if s is not None], stats


def test_gap_counts_loss():
    out, st = run([0, 1, 2, 5, 6, 10])
    assert [s.seq for s in out] == [0, 1, 2, 5, 6, 10]
    assert st.lost == 2 + 3 and st.received == 6 and st.rejected == 0


def test_duplicates_and_reordering_dropped():
    out, st = run([0, 1, 1, 3, 2, 3, 1, 4])
    assert [s.seq for s in out] == [0, 1, 3, 4]
    assert st.duplicated == 3 and st.reordered == 1      # 1, 3, 1 repeated; 2 late
    assert st.reasons == {"duplicated": 3, "reordered": 1}
    assert st.lost == 1                                   # 2 missed its slot


def test_wraparound_of_seq_and_device_time():
    seqs = [2**32 - 2, 2**32 - 1, 2**32, 2**32 + 2]
    t = [2**32 - 2000, 2**32 - 1000, 0, 2000]
    out, st = run(seqs, t)
    assert [s.seq for s in out] == seqs                   # unwrapped, keeps counting
    np.testing.assert_allclose(np.diff([s.t_device for s in out]), [1e-3, 1e-3, 2e-3])
    assert st.lost == 1 and st.rejected == 0


def test_device_restart_resets_tracking():
    out, st = run([500, 501, 502, 0, 1])
    assert [s.seq for s in out] == [500, 501, 502, 0, 1]
    assert st.restarts == 1 and st.lost == 0 and st.rejected == 0


class FakeClock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_watchdog_trips_and_holds_until_reengage():
    clk = FakeClock()
    wd = Watchdog(timeout=0.050, clock=clk)
    assert wd.tripped and not wd.ready_to_reengage        # held before any sample
    for _ in range(10):
        clk.t += 0.001
        wd.feed(clk.t)
    assert wd.ready_to_reengage and wd.reengage() and not wd.tripped
    clk.t += 0.049
    assert not wd.tripped
    clk.t += 0.002                                        # 51 ms without a valid sample
    assert wd.tripped and wd.trips == 1 and not wd.ready_to_reengage
    assert not wd.reengage()                              # nothing to re-engage on
    for _ in range(100):                                  # stream comes back ...
        clk.t += 0.001
        wd.feed(clk.t)
    assert wd.tripped and wd.ready_to_reengage            # ... but the hold stays
    assert wd.reengage() and not wd.tripped and wd.trips == 1


def test_watchdog_catches_gap_nobody_checked():
    clk = FakeClock()
    wd = Watchdog(0.05, clock=clk)
    wd.feed(clk.t)
    wd.reengage()
    clk.t += 0.2
    wd.feed(clk.t)                                        # sample after a 200 ms gap
    assert wd.tripped and wd.trips == 1


def test_watchdog_rejects_bad_timeout():
    with pytest.raises(ValueError):
        Watchdog(0)

"""Sequence tracking (loss, duplicates, reordering, wrap-around, restarts) and the watchdog."""

import numpy as np
import pytest

from footteleop.input import InputStats, SequenceTracker, Watchdog
from footteleop.input.base import MAX_TIME_JUMP, Frame

F = np.full(8, 5.6)


def run(seqs, t_us=None, t_host=None, sessions=None):
    stats = InputStats()
    tr = SequenceTracker(stats)
    t_us = [1000 * (s % 2**22) for s in seqs] if t_us is None else t_us
    t_host = [0.0] * len(seqs) if t_host is None else t_host
    sessions = [None] * len(seqs) if sessions is None else sessions
    out = [tr.accept(Frame(s % 2**32, t % 2**32, F, b), h)
           for s, t, h, b in zip(seqs, t_us, t_host, sessions)]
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


def test_backward_jump_without_a_signal_is_stale_not_a_restart():
    # issue 14: old frames far behind used to be taken as a device restart and moved the arm
    out, st = run([500, 501, 502, 0, 1, 100, 503])
    assert [s.seq for s in out] == [500, 501, 502, 503]
    assert st.restarts == 0 and st.stale == 3 and st.lost == 0
    assert st.reasons == {"stale": 3}


def test_device_restart_by_session_id():
    out, st = run([500, 501, 502, 0, 1, 503, 2], sessions=[7, 7, 7, 8, 8, 7, 8])
    assert [s.seq for s in out] == [500, 501, 502, 0, 1, 2]
    assert st.restarts == 1 and st.lost == 0
    assert st.reasons == {"stale": 1}              # a late frame of the retired session 7


def test_device_restart_after_a_silence_longer_than_the_watchdog():
    h = [0.0, 0.001, 0.002, 0.003 + 0.049, 0.003 + 0.051, 0.055, 0.056, 0.057]
    out, st = run([500, 501, 502, 0, 0, 1, 2, 3], t_host=h)
    # the first 0 came within 49 ms: stale; after the silence 0, 1 are a candidate, 2 confirms
    assert [s.seq for s in out] == [500, 501, 502, 2, 3]
    assert st.restarts == 1 and st.stale == 3 and st.lost == 0


def test_time_jumps_refused():
    seqs = [0, 1, 2, 3, 4, 5]
    t = [0, 1000, 500, 2 * 10**9, 4000, 5000]                # back 0.5 ms; forward 2000 s
    out, st = run(seqs, t, t_host=[0.001 * k for k in range(6)])
    assert [s.seq for s in out] == [0, 1, 4, 5] and st.time_jumps == 2
    assert st.reasons == {"time_jump": 2} and st.lost == 2     # 2, 3 never arrived valid
    assert np.all(np.diff([s.t_device for s in out]) > 0)


def test_a_clock_jump_with_the_sequence_going_on_one_step_at_a_time_stays_refused():
    """The device's own period (seq vs t_us) vouches only for a gap the sequence shows: five
    consecutive frames, each one step on, with the clock 5 s ahead are refused, every one."""
    seqs = list(range(60))
    t = [1000 * k + (5 * 10**6 if 40 <= k < 45 else 0) for k in seqs]
    out, st = run(seqs, t, t_host=[0.001 * k for k in seqs], sessions=[7] * 60)
    assert [s.seq for s in out] == [k for k in seqs if not 40 <= k < 45]
    assert st.time_jumps == 5 and st.reasons == {"time_jump": 5} and st.lost == 5


def test_a_backlog_read_late_then_frames_the_device_dropped_do_not_lock_the_stream_out():
    """Issue 14 (the live pty test's "arm did not move in 120 s"): the host opens the port and
    reads nothing for 1.5 s (a slow start); the device's buffer holds frames 0..409, drops
    410..1500 while full (seq and clock go on), then the host drains the backlog in 4 ms and
    reads on in real time. The last buffered frame was read 1.09 s after it was sent, so every
    fresh frame's clock is ahead of the host's elapsed time since then by ~1.09 s > 1 s; refused
    frames never move that reference, so all later frames were refused ("time_jump") and, the
    stream having session ids, it never recovered (the watchdog held the arm for good). The
    sequence gap (1091 frames at the device's 1 ms period) explains the clock step."""
    old = list(range(410))
    fresh = list(range(1501, 2501))
    seqs = old + fresh
    t_us = [1000 * k for k in seqs]                       # the device's clock: 1 kHz
    h = [1.5 + 1e-5 * k for k in old] + [k / 1000.0 + 2e-4 for k in fresh]
    # the host-time bound alone refuses the last frame (the mechanism is exercised)
    assert (t_us[-1] - t_us[409]) * 1e-6 > (h[-1] - h[409]) + MAX_TIME_JUMP
    out, st = run(seqs, t_us, t_host=h, sessions=[7] * len(seqs))
    got = [s.seq for s in out]
    assert got[:410] == old and got[-1] == fresh[-1]
    # a gap of 1091 is implausible within the first 4.5 ms of host time (seq_jump): the few
    # frames read then are refused, everything after is accepted
    n_jump = st.reasons.get("seq_jump", 0)
    assert got[410:] == fresh[n_jump:] and n_jump < 10
    assert st.time_jumps == 0 and st.restarts == 0 and st.lost == fresh[n_jump] - 410
    assert np.all(np.diff([s.t_device for s in out]) > 0)


def test_implausible_forward_jump_not_counted_lost():
    out, st = run([0, 1, 10**9, 2, 3], t_host=[0.0, 0.001, 0.002, 0.003, 0.004])
    assert [s.seq for s in out] == [0, 1, 2, 3]
    assert st.lost == 0 and st.reasons == {"seq_jump": 1}


def test_arrival_rate_never_negative():
    out, st = run(list(range(200)), t_host=[0.001 * k for k in range(200)])
    assert abs(st.rate_hz - 1000.0) < 1e-6
    _, st2 = run([5, 6, 0, 1], t_host=[0.0, 0.0, 0.0, 0.0])
    assert st2.rate_hz is None                                 # no host time passed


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

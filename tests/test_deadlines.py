"""Deadline accounting (teleop/deadlines.py) and the realtime setup (teleop/realtime.py), on
synthetic timestamps and without asserting on any measured time."""

from __future__ import annotations

import gc

import numpy as np
import pytest

from footteleop.teleop.deadlines import CycleTrace
from footteleop.teleop.realtime import IdleGC, enter_realtime, freeze_setup, leave_realtime

MS = 1_000_000  # ns


def _run(trace, cycles):
    """cycles: [(start_ns, [stage end ns, ...]), ...]"""
    for start, marks in cycles:
        trace.start(start)
        for j, t in enumerate(marks):
            trace.mark(j, t)
        trace.end()


def test_misses_count_busy_and_start_jitter_and_the_worst_cycle_is_broken_down():
    tr = CycleTrace(1e-3, ("foot", "hands", "viewer"), n=100, ring=8)
    cycles = []
    for k in range(10):
        s = k * MS
        cycles.append((s, [s + 200_000, s + 400_000, s + 450_000]))
    cycles[4] = (4 * MS, [4 * MS + 300_000, 4 * MS + 1_300_000, 4 * MS + 1_400_000])  # busy 1.4 ms
    cycles[7] = (int(7.2 * MS), [int(7.2 * MS) + 100, int(7.2 * MS) + 200, int(7.2 * MS) + 300])
    cycles[8] = (int(9.3 * MS), [int(9.3 * MS) + 100, int(9.3 * MS) + 200, int(9.3 * MS) + 300])
    cycles[9] = (int(10.3 * MS), [int(10.3 * MS) + 100, int(10.3 * MS) + 200, int(10.3 * MS) + 300])
    _run(tr, cycles)
    r = tr.report()
    # cycle 4: busy > period; cycle 8 starts 2.1 ms after cycle 7 (jitter 1.1 ms > period);
    # cycle 7 starts 1.2 ms after cycle 6 (jitter 0.2 ms, inside)
    assert (r["busy_misses"], r["jitter_misses"], r["deadline_misses"]) == (1, 1, 2)
    assert r["deadline_miss_fraction"] == pytest.approx(0.2)
    w = r["worst_cycle"]
    assert w["index"] == 4 and w["busy_us"] == pytest.approx(1400.0)
    assert w["stages_us"] == pytest.approx({"foot": 300.0, "hands": 1000.0, "viewer": 100.0})
    assert r["cycle_us"]["max"] == pytest.approx(1400.0) and r["cycle_us"]["n"] == 10
    assert r["cycle_us"]["p50"] <= r["cycle_us"]["p99"] <= r["cycle_us"]["p999"] <= 1400.0
    rows = tr.last_rows_us()
    assert rows.shape == (8, 3)                       # the ring keeps the last 8 cycles
    np.testing.assert_allclose(rows[-1], [0.1, 0.1, 0.1])


def test_work_after_the_commands_counts_apart_from_the_busy_time():
    """command= names the stamp where the commands are out: busy ends there, the accounting after
    it is work_us (and work_over_period), not a busy miss."""
    tr = CycleTrace(1e-3, ("foot", "hands", "account"), n=100, ring=8, command="hands")
    cycles = [(k * MS, [k * MS + 200_000, k * MS + 600_000, k * MS + 900_000]) for k in range(5)]
    cycles[2] = (2 * MS, [2 * MS + 200_000, 2 * MS + 700_000, 2 * MS + 1_200_000])  # work 1.2 ms
    _run(tr, cycles)
    r = tr.report()
    assert r["command_after"] == "hands" and r["busy_misses"] == 0
    assert r["cycle_us"]["max"] == pytest.approx(700.0)
    assert r["work_us"]["max"] == pytest.approx(1200.0) and r["work_over_period"] == 1
    assert "after 'hands'" in r["miss_definition"]
    assert "work_us" not in CycleTrace(1e-3, ("a", "b")).report()     # command = the last stamp


def test_the_ring_wraps_without_growing():
    tr = CycleTrace(1e-3, ("a",), n=16, ring=4)
    _run(tr, [(k * MS, [k * MS + 10_000]) for k in range(100)])
    assert tr.count == 100 and tr.busy.size == 16 and tr.rows.shape == (4, 2)
    assert tr.report()["deadline_misses"] == 0


def test_enter_realtime_never_fails_and_leave_restores_gc():
    was = gc.isenabled()
    rep = enter_realtime()
    try:
        assert not gc.isenabled()
        assert "frozen" in rep["gc"] and "cpu" in rep
        assert rep["scheduler"].startswith(("SCHED_FIFO", "SCHED_OTHER"))  # granted or why not
    finally:
        leave_realtime(rep)
    assert gc.isenabled() == was and gc.get_freeze_count() == 0


def test_freeze_setup_takes_the_setup_out_of_full_collections():
    """After freeze_setup a full collection no longer walks what existed before it (the objects
    of the oldest generation move to the permanent one), and automatic collection stays on."""
    keep = [[i] for i in range(50_000)]                # a setup's worth of tracked objects
    gc.collect()
    before = len(gc.get_objects(generation=2))
    assert before > 50_000
    try:
        rep = freeze_setup()
        assert rep.startswith("setup frozen (") and "automatic collection on" in rep
        assert gc.isenabled() and gc.get_freeze_count() > 50_000
        assert len(gc.get_objects(generation=2)) < 0.05 * before
    finally:
        gc.unfreeze()
    assert gc.get_freeze_count() == 0 and len(keep) == 50_000


def test_idle_gc_collects_only_with_garbage_and_slack():
    idle = IdleGC(threshold=10, min_slack=1e-3)
    gc.disable()
    try:
        junk = [[i] for i in range(100)]               # noqa: F841 - allocations count
        assert not idle.collect(0.5e-3)                # no time: nothing runs
        assert idle.collect(2e-3) and idle.collections == 1
        assert not idle.collect(2e-3)                  # just collected: nothing waits
    finally:
        gc.enable()


def test_profile_worst_cycles_split_the_slowest_cycles_by_stage():
    from footteleop.bench.profile import worst_cycles

    total = np.array([100, 900, 200, 500]) * 1000
    sinks = {"ik": [50_000, 100_000, 60_000, 400_000], "modes": [10_000, 700_000, 20_000, 50_000],
             "signal": [1, 2]}                          # called on fewer cycles: left out
    w = worst_cycles(total, sinks, k=2)
    assert [x["cycle"] for x in w] == [1, 3]
    assert w[0]["stages_us"] == pytest.approx({"ik": 100.0, "modes": 700.0, "pipeline (rest)": 100.0})
    assert w[1]["total_us"] == pytest.approx(500.0)

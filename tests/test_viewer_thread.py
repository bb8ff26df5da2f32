"""ViewerThread: publish() is O(1) and meshcat-free, drawing is capped at <= 60 Hz, latest wins."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from footteleop.viewer import ViewerError
from footteleop.viewer.state import ViewerState
from footteleop.viewer.thread import ViewerThread


class FakeViewer:
    """Records the thread and time of each update; can be made to block."""

    def __init__(self):
        self.calls: list[tuple[str, float, ViewerState]] = []
        self.gate = threading.Event()
        self.gate.set()

    def update(self, state):
        self.gate.wait()
        self.calls.append((threading.current_thread().name, time.monotonic(), state))


def _state(i: int) -> ViewerState:
    return ViewerState(q={"foot": np.full(7, float(i))}, pedal=np.array([i, 0, 0, 0.0]),
                       tip_commanded=np.zeros(3), tip_actual=np.zeros(3),
                       modes=np.array([i % 2, 0, 0, 0], bool), clutch=bool(i % 3), t=i * 1e-3)


@pytest.mark.parametrize("rate", [0, -1, 61, 1000])
def test_rate_outside_0_60_is_refused(rate):
    with pytest.raises(ViewerError, match="rate_hz"):
        ViewerThread(FakeViewer(), rate_hz=rate)


def test_draws_at_most_rate_hz_and_latest_wins():
    fake = FakeViewer()
    rate = 60.0
    with ViewerThread(fake, rate_hz=rate) as vt:
        i = 0
        t_end = time.monotonic() + 0.6
        while time.monotonic() < t_end:  # a 1 kHz-ish "control loop"
            vt.publish(_state(i))
            i += 1
            time.sleep(0.001)
        last = i - 1
        deadline = time.monotonic() + 60   # let the thread draw the final snapshot (a loaded
        while time.monotonic() < deadline:  # host may take a while: wait on the condition)
            if fake.calls and fake.calls[-1][2].t == last * 1e-3:
                break
            time.sleep(0.02)
    # the thread's own stamp of each draw's start: the cap is on when draws start (the fake's
    # stamp inside update() can be late by a stall of the thread in between: two fake stamps
    # 0.05 ms apart after a 39 ms late one were seen on a loaded host, 21 Dec)
    starts = np.array(vt.draw_times)
    assert len(starts) >= 2 and len(starts) == len(fake.calls)
    # every gap between draws is at least one period (sleep never returns early)
    assert np.diff(starts).min() >= 1.0 / rate - 1e-4
    # ... and each draw ran after its start
    assert all(c[1] >= s for c, s in zip(fake.calls, starts))
    assert vt.published == i
    assert vt.drawn == len(fake.calls) < i  # older snapshots were dropped, not queued
    assert fake.calls[-1][2].t == pytest.approx(last * 1e-3)  # the newest one was drawn
    assert all(name == "footteleop-viewer" for name, _, _ in fake.calls)


def test_publish_does_not_wait_for_a_stuck_viewer():
    fake = FakeViewer()
    fake.gate.clear()  # update() blocks, as with a hung meshcat server
    vt = ViewerThread(fake, rate_hz=60).start()
    try:
        vt.publish(_state(0))
        time.sleep(0.05)  # the thread is now inside update(), blocked
        done = threading.Event()

        def loop():
            for k in range(1, 2001):
                vt.publish(_state(k))
            done.set()

        threading.Thread(target=loop, daemon=True).start()
        assert done.wait(10), "publish() blocked while the viewer was stuck"
        assert vt.published == 2001
    finally:
        fake.gate.set()
        vt.stop()


def test_publish_copies_the_snapshot():
    fake = FakeViewer()
    fake.gate.clear()
    vt = ViewerThread(fake, rate_hz=60)
    s = _state(1)
    vt.publish(s)
    s.q["foot"][:] = -5.0  # the loop reuses its buffers
    s.pedal[:] = -5.0
    taken = vt._take()
    assert np.all(taken.q["foot"] == 1.0) and taken.pedal[0] == 1.0


def test_publish_never_calls_meshcat(monkeypatch):
    """With a real SceneViewer on a recording window: every send comes from the viewer thread."""
    from test_viewer_scene import RecordingWindow, demo_scene

    import meshcat

    from footteleop.viewer.scene import SceneViewer

    window = RecordingWindow()
    sv = SceneViewer(demo_scene(), meshcat.Visualizer(window=window))
    window.commands.clear()
    main = threading.current_thread().name
    arm = sv.arms[0]
    with ViewerThread(sv, rate_hz=60) as vt:
        for k in range(200):
            st = sv.home_state()
            st.q[arm.name] = st.q[arm.name] + 1e-3 * k
            vt.publish(st)
            assert not any(t == main for t, _ in window.commands), "publish() sent to meshcat"
            time.sleep(0.001)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not vt.drawn:
            time.sleep(0.02)
    assert window.commands, "the viewer thread drew nothing"
    assert {t for t, _ in window.commands} == {"footteleop-viewer"}

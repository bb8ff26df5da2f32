"""ViewerProcess: the loop writes shared memory (seqlock), a child draws; a dead or stuck viewer
is noticed without blocking the writer, and the writer goes on."""

from __future__ import annotations

import time

import numpy as np
import pytest

from footteleop.viewer import ViewerError, ViewerState
from footteleop.viewer.process import ViewerProcess
from footteleop.viewer.shared import SharedState

import viewer_fakes
from test_live_helpers import no_loop_outlives_its_test  # noqa: F401 (autouse: stops leftover loops)

ARMS = [("left", 7), ("right", 7), ("foot", 7)]


def _state(t: float, k: float = 0.0) -> ViewerState:
    return ViewerState(q={a: np.full(n, k) for a, n in ARMS}, pedal=np.arange(4) + k,
                       tip_commanded=np.array([k, 0, 0]), modes=np.array([1, 0, 1, 0], bool),
                       saturated=np.array([0, 1, 0, 0], bool), clutch=True, t=t)


def _until(cond, timeout: float = 60.0) -> bool:
    """Wait (generously) for a condition instead of asserting on elapsed time."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(0.01)
    return cond()


def test_shared_state_round_trip_and_torn_reads_are_refused():
    ss = SharedState(ARMS)
    try:
        ss.write(_state(0.25, 3.0))
        data, seq = ss.read()
        assert seq == 2
        st = ss.state(data)
        assert st.t == 0.25 and st.clutch and st.tip_actual is None
        np.testing.assert_array_equal(st.q["right"], np.full(7, 3.0))
        np.testing.assert_array_equal(st.pedal, np.arange(4) + 3.0)
        np.testing.assert_array_equal(st.modes, [True, False, True, False])
        np.testing.assert_array_equal(st.saturated, [False, True, False, False])
        ss.header[0] += 1                         # a writer stopped mid-write (odd sequence)
        assert ss.read(tries=10) == (None, -1)
        ss.header[0] += 1
        assert ss.read()[1] == 4
        ss.write(ViewerState(q={"foot": np.ones(7)}, t=1.0))   # no saturated flag: False
        assert not ss.state(ss.read()[0]).saturated.any()
    finally:
        ss.close()


def test_the_child_draws_the_newest_state_and_reports_its_camera():
    with ViewerProcess(ARMS, viewer_fakes.make, ("ok",), rate_hz=60) as vp:
        assert vp.camera_position == [1.0, 2.0, 3.0] and vp.camera_fov == 75.0
        for k in range(200):
            vp.publish(_state(k * 1e-3))
        assert _until(lambda: vp.last_drawn_t == pytest.approx(0.199))
        assert vp.published == 200 and 1 <= vp.drawn < 200   # latest wins, nothing queued
        assert vp.check() is None
    st = vp.status()
    assert st["published"] == 200 and st["errors"] == 0 and not st["dead"]


def test_a_broken_viewer_fails_start_with_one_line():
    with pytest.raises(ViewerError, match="no meshcat here"):
        ViewerProcess(ARMS, viewer_fakes.make, ("broken",)).start()


@pytest.mark.parametrize("mode, words", [("stuck", "stalled"), ("die", "died")])
def test_a_stuck_or_dead_viewer_is_noticed_once_and_publish_goes_on(mode, words):
    notices = []
    vp = ViewerProcess(ARMS, viewer_fakes.make, (mode,), rate_hz=60, stall_s=0.3,
                       alert=notices.append).start()
    try:
        vp.publish(_state(2.0))                     # the viewer hangs (or exits) on this one
        assert _until(lambda: vp.check() is not None or bool(notices))
        for k in range(5000):                       # the writer never waits for the child
            vp.publish(_state(3.0 + k))
            vp.check()
        assert len([n for n in notices if words in n]) == 1, notices
        assert vp.published == 5001
    finally:
        vp.stop(timeout=1.0)
    assert vp.status()["notices"] == notices


def test_failing_updates_are_counted_and_reported_once():
    notices = []
    with ViewerProcess(ARMS, viewer_fakes.make, ("fail",), rate_hz=60, alert=notices.append) as vp:
        k = 0
        while not _until(lambda: vp.errors >= 3, timeout=0.05) and k < 6000:
            k += 1
            vp.publish(_state(1.0 + k))
            vp.check()
        assert vp.errors >= 3
        vp.check()
    assert len(notices) == 1 and "meshcat server gone" in notices[0]


def test_the_live_loop_notices_a_stuck_viewer_once_and_keeps_stepping():
    from footteleop.device import FootInterface
    from footteleop.input import open_input
    from footteleop.robot import load_scene
    from footteleop.teleop import Pipeline
    from footteleop.teleop.live import LiveConfig, LiveLoop, theoretical_kinematic

    from test_live_helpers import run_in_thread

    dev, scene = FootInterface.default(), load_scene()
    pipe = Pipeline(theoretical_kinematic(dev), device=dev, scene=scene, sample_hz=50.0)
    alerts, after = [], []
    vp = ViewerProcess([(a.name, a.model.nq) for a in scene.arms], viewer_fakes.make, ("stuck",),
                       rate_hz=60, stall_s=0.3).start()
    try:
        with open_input("sim:subject03") as src:
            loop = LiveLoop(src, pipe, LiveConfig(tare=False, auto_engage=0.05), viewer=vp,
                            alert=alerts.append, input_rate_hz=50.0,
                            on_cycle=lambda lp, out, s: after.append(1) if lp.viewer_notices else None)
            th, box = run_in_thread(loop, 120.0)
            assert _until(lambda: len(after) > 200, timeout=110)   # cycles after the notice
            loop.stop()
            th.join(30)
    finally:
        vp.stop(timeout=1.0)
    rep = box["report"]
    stalled = [a for a in alerts if "viewer stalled" in a]
    assert len(stalled) == 1 and rep["viewer"]["notices"] == stalled
    assert rep["viewer"]["stalls"] == 1 and rep["loop"]["cycles"] > 200
    assert rep["deadlines"]["cycles"] == rep["loop"]["cycles"]

"""footteleop.demo pieces in-process: HandArm (step = batch, tracking), report helpers, pacing,
the viewer snapshot, and the partial report on Ctrl-C."""

import numpy as np
import pytest

from footteleop.demo import DemoOptions, HandArm, ThirdHand
from footteleop.demo.report import ArmStats, percentiles, timing, worst
from footteleop.hands import ScriptedHands


@pytest.fixture(scope="module")
def scene():
    from footteleop.robot import load_scene

    return load_scene()


def test_hand_arm_at_zero_offset_stays_home(scene):
    h = HandArm(scene.arm("left"), scene, 1e-3)
    for _ in range(200):
        q = h.step(np.zeros(4))
    assert np.allclose(q, scene.arm("left").q_home, atol=1e-9)
    assert np.allclose(h.r, h.r_home)


def test_hand_arm_step_equals_batch_and_tracks_the_pattern(scene):
    src = ScriptedHands()
    offs = np.array([src.poses(k * 1e-3)["right"] for k in range(3000)])
    a, b = HandArm(scene.arm("right"), scene, 1e-3), HandArm(scene.arm("right"), scene, 1e-3)
    Q = a.batch(offs)
    Q2 = np.array([b.step(o).copy() for o in offs])
    assert np.array_equal(Q, Q2)
    assert a.rcm_error < 1e-6 and a.tip_error < 1e-3
    # the tip really went where the RCM coordinates say (forward kinematics, not IK's word)
    arm = scene.arm("right")
    R, t = a.ik.target(a.r)
    assert np.linalg.norm(arm.tool_pose(Q[-1]).translation - t) < 1e-3
    assert arm.rcm_error(Q[-1]) < 1e-6
    assert np.abs(Q[-1] - arm.q_home).max() > 0.02


def test_report_helpers():
    x = np.linspace(0, 1, 101)
    assert percentiles(x, 1e3) == {"max": 1000.0, "p99": pytest.approx(990.0)}
    assert percentiles([], 1.0) == {"max": None, "p99": None}
    assert timing([1e-6, 3e-6])["max"] == pytest.approx(3.0)
    per = {"a": {"k": {"max": 1.0, "p99": 0.5}}, "b": {"k": {"max": 0.2, "p99": 0.9}}}
    assert worst(per, "k") == {"max": 1.0, "p99": 0.9}


def test_arm_stats_counts_limit_violations(scene):
    arm = scene.arm("foot")
    st = ArmStats(arm, 3)
    st.record(0, 0.0, 0.0, arm.q_home, 1e-6)
    bad = arm.q_home.copy()
    bad[3] = arm.q_max[3] + 0.01
    st.record(1, 0.0, 0.0, bad, 1e-6)
    st.record(2, 0.0, 0.0, arm.q_home, 1e-6)
    s = st.summary()
    assert s["joint_limit_violations"] == 1
    assert s["max_joint_excursion_rad"] == pytest.approx(arm.q_max[3] + 0.01 - arm.q_home[3])


@pytest.fixture(scope="module")
def short_demo(scene):
    return ThirdHand(DemoOptions("subject09.csv", speed=4.0, duration=1.0), scene=scene)


def test_speed_paces_on_the_wall_clock_and_publishes_snapshots(short_demo):
    got = []
    r = short_demo.run(publish=got.append, publish_hz=20.0)
    # cycle k is due at k dt / speed: the run cannot end before its last cycle was due
    assert r["wall_s"] >= r["replayed_s"] / 4.0 - 0.01
    assert r["max_lag_ms"] is not None
    assert 2 <= len(got) <= 20.0 * r["wall_s"] + 2   # <= publish_hz, plus the final snapshot
    s = got[-1]
    assert set(s.q) == {"foot", "left", "right"}
    assert s.tip_commanded.shape == (3,) and s.tip_actual.shape == (3,)
    assert np.linalg.norm(s.tip_commanded - s.tip_actual) < 1e-3
    assert s.modes.shape == (4,) and isinstance(s.clutch, bool)


def test_ctrl_c_in_the_loop_gives_a_partial_report(scene):
    demo = ThirdHand(DemoOptions("subject09.csv", speed=0.0, duration=2.0), scene=scene)
    calls = []

    def publish(state):
        calls.append(state.t)
        if len(calls) == 3:
            raise KeyboardInterrupt

    r = demo.run(publish=publish, publish_hz=1e6)
    assert r["interrupted"] is True
    assert 0 < r["cycles"] < 2001
    assert r["per_arm"]["left"]["rcm_error_mm"]["max"] is not None


def test_replay_re_engages_after_a_gap_in_the_recording(scene, tmp_path):
    """The cohort's recordings pause 30 s between blocks: the input-loss hold latches, and the
    replayed operator must engage again when samples resume, or the foot arm stays still."""
    from footteleop.device import FootInterface
    from footteleop.mapping import fit_mapping
    from footteleop.paths import resolve_recording
    from footteleop.recording import read_recording, write_recording

    rec = read_recording(resolve_recording("subject09.csv"))
    fit_mapping("ridge", rec, FootInterface.default()).save(tmp_path / "model.json")
    cut = rec.subset((rec.t < 12.0) | ((rec.t > 13.0) & (rec.t < 22.0)))
    write_recording(tmp_path / "gap.csv", cut)
    demo = ThirdHand(DemoOptions(str(tmp_path / "gap.csv"), speed=0.0,
                                 subject_model=str(tmp_path / "model.json")), scene=scene)
    r = demo.run()
    foot = r["per_arm"]["foot"]["pipeline"]
    assert foot["holds"]["input_loss"] == 1
    assert foot["engages"] == 2
    assert r["subject_model"] == str(tmp_path / "model.json")
    assert r["mapping"] == "ridge"

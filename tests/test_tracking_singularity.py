"""Subject 08's worst episode: the arm slowed near the wrist alignment, then the reference's
catch-up (teleop/saturation.py, docs/teleop-ik.md "Why the arm cannot follow").

The replay is subject08's diagonal block from its start to t = 360.5 s (synthetic cohort v1, a
fresh default pipeline, ~118 s of 1 kHz cycles; the same episode as in the whole replay). At
t = 359.55-359.66 s the command drives tilt down at ~15-20 deg/s at 187-190 mm insertion with
q6 ~188 deg (joints 5 and 7 nearly aligned at 180): the manipulability is 0.15 x home, the IK's
slow-down at 0.47-0.66, joint 1 at its velocity limit (the RCM + tip share scaled to 0.27-0.79),
the roll and posture shares cut. The arm lags by 0.5 mm and the saturation holds the reference
(tilt once, roll for ~45 cycles). Until 21 Dec a clamp restarted the coordinate from rest, so
the tilt reference fell 3.4 deg behind the command's smoothed trajectory for 0.7 s after a single
clamp: 11.4 mm against the smoothed command, while the arm tracked the reference within 0.1 mm.
"""

import pytest

from footteleop.recording import read_recording
from footteleop.teleop import Pipeline

WINDOW_END_S = 360.5


@pytest.fixture(scope="module")
def run08():
    rec = read_recording("subject08.csv")
    p = Pipeline.from_recording(rec)
    start = rec.t[rec.block == "diagonal"][0]
    sub = rec.subset((rec.t >= start) & (rec.t <= WINDOW_END_S))
    return p, p.run(sub)


@pytest.mark.slow
def test_slowed_arm_is_held_and_the_command_tracked(run08):
    p, res = run08
    rep = res.report
    drv = res.reason == ""
    t = res.t
    ep = drv & (t >= 359.5) & (t <= 360.3)
    # the episode is real: the arm is slowed (scale < 1) and the saturation holds the reference
    assert res.ik_scale[ep].min() < 0.6
    assert res.saturated[ep].any(axis=1).sum() > 10
    assert rep["mapping_shifts"] == 0
    assert rep["rcm_error_mm"]["max"] < 0.5
    assert rep["joint_limit_violations"] == 0 and rep["velocity_limit_violations"] == 0
    e = res.smoothed_error[ep].max() * 1e3
    trk = rep["command_tracking_error_smoothed_mm"]
    print(f"\nsubject08 window: episode max {e:.3f} mm, window {trk}, saturated "
          f"{rep['saturated_fraction']:.5f}")
    # issue 11's goal against the command's unclamped smoothed trajectory (11.4 mm until 21 Dec)
    assert e <= 2.0 and trk["max"] <= 2.0

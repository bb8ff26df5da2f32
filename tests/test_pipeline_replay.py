"""Subject 9 (synthetic cohort) replayed through the whole pipeline at 1 kHz, block by block, so
that together the cases cover the whole recording.

Model: the default mapping fitted on the recording's single1 block (Pipeline.from_recording).
Musts (issue 4): RCM error < 0.5 mm, tip tracking error max < 1 mm (every cycle), zero joint-limit
and velocity-limit violations, no sample rejected.
"""

import numpy as np
import pytest

from footteleop.recording import read_recording
from footteleop.teleop import Pipeline


@pytest.fixture(scope="module")
def subject9():
    return read_recording("subject09.csv")


@pytest.mark.parametrize("block", ["single1", "single2", "diagonal"])
def test_replay_block(subject9, block):
    rec = subject9
    p = Pipeline.from_recording(rec)
    res = p.run(rec.select(block=block))
    rep = res.report
    assert rep["synthetic"] is True
    assert rep["samples"] == int(np.sum(rec.block == block))
    assert rep["faults"] == {}
    assert rep["rcm_error_mm"]["max"] < 0.5, rep
    assert rep["tracking_error_mm"]["max"] < 1.0, rep   # every cycle, not a percentile
    assert rep["joint_limit_violations"] == 0 and rep["velocity_limit_violations"] == 0, rep
    assert np.all(res.q >= p.q_min) and np.all(res.q <= p.q_max)
    # the foot really drove the instrument: every RCM coordinate moved
    span = res.r.max(axis=0) - res.r.min(axis=0)
    assert np.all(span > [0.05, 0.05, 0.005, 0.05]), span
    assert (~res.hold).mean() > 0.5


def test_diagonal_episode_keeps_tip_and_rcm(subject9):
    """Regression: the diagonal-block episode at r ~ (-33 deg, 0, 171 mm, 60 deg).

    There pan and roll together need more than joint 7's range on the arm's posture branch; the
    old single weighted solve spent the velocity budget on an elbow swivel and let the tip fall
    18.5 mm behind for 0.88 s; with roll one priority level below RCM + tip, the roll lags instead
    (docs/teleop-ik.md). Replays the first 17.5 s of the block (the episode is at 16.3-17.2 s).
    """
    rec = subject9
    p = Pipeline.from_recording(rec)
    blk = rec.block == "diagonal"
    t, F = rec.t[blk], rec.forces[blk]
    keep = t <= t[0] + 17.5
    res = p.run(F[keep], t=t[keep])
    rep = res.report
    assert rep["faults"] == {}
    hit = (res.r[:, 3] > np.radians(58)) & (np.abs(res.r[:, 0] - np.radians(-33)) < np.radians(3))
    assert hit.sum() > 200, hit.sum()  # the episode is in the window
    assert rep["tracking_error_mm"]["max"] < 1.0, rep
    assert rep["rcm_error_mm"]["max"] < 0.5, rep
    assert rep["joint_limit_violations"] == 0 and rep["velocity_limit_violations"] == 0, rep

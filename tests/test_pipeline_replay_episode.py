"""Regression: the subject 9 diagonal-block episode at r ~ (-33 deg, 0, 171 mm, 60 deg) (synthetic
cohort). There pan and roll together need more than joint 7's range on the arm's posture branch;
the other joints can only make roll through a large elbow swivel. The old single weighted solve
spent the velocity budget on that swivel and let the tip fall 18.5 mm behind for 0.88 s; with
roll one priority level below RCM + tip, the roll lags instead (docs/teleop-ik.md).

Replays the first 17.5 s of the block (the episode is at 16.3-17.2 s), not the whole block.
"""

import numpy as np

from footteleop.teleop import Pipeline
from test_pipeline_replay_diagonal import subject9


def test_diagonal_episode_keeps_tip_and_rcm():
    rec = subject9()
    p = Pipeline.from_recording(rec)
    blk = rec.block == "diagonal"
    t, F = rec.t[blk], rec.forces[blk]
    keep = t <= t[0] + 17.5
    res = p.run(F[keep], t=t[keep])
    rep = res.report
    assert rep["faults"] == {}
    # the episode is in the window: the smoothed roll reaches 60 deg at pan ~ -33 deg
    hit = (res.r[:, 3] > np.radians(58)) & (np.abs(res.r[:, 0] - np.radians(-33)) < np.radians(3))
    assert hit.sum() > 200, hit.sum()
    assert rep["tracking_error_mm"]["max"] < 1.0, rep
    assert rep["rcm_error_mm"]["max"] < 0.5, rep
    assert rep["joint_limit_violations"] == 0 and rep["velocity_limit_violations"] == 0, rep

"""Subject 9's single1 block replayed through the whole pipeline at 1 kHz (the synthetic cohort's
subject 9; the three test_pipeline_replay_*.py files together cover the whole recording, split
so that each file stays within the test time budget).

Model: the default mapping fitted on the recording's single1 block (Pipeline.from_recording).
Musts (issue 4): RCM error < 0.5 mm, tip tracking error max < 1 mm (every cycle), zero joint-limit and
velocity-limit violations, no sample rejected.
"""

import numpy as np

from footteleop.paths import resolve_recording
from footteleop.recording import read_recording
from footteleop.teleop import Pipeline

BLOCK = "single1"


def subject9():
    try:
        return read_recording(resolve_recording("subject09.csv"))
    except Exception:   # cohort not shipped yet: the same subject, simulated from its seed
        from footteleop.subjects.cohort import cohort_params
        from footteleop.subjects.model import simulate

        return simulate(cohort_params()[8])


def test_replay_block():
    rec = subject9()
    p = Pipeline.from_recording(rec)
    res = p.run(rec.select(block=BLOCK))
    rep = res.report
    assert rep["synthetic"] is True
    assert rep["samples"] == int(np.sum(rec.block == BLOCK))
    assert rep["faults"] == {}
    assert rep["rcm_error_mm"]["max"] < 0.5, rep
    assert rep["tracking_error_mm"]["max"] < 1.0, rep   # every cycle, not a percentile
    assert rep["joint_limit_violations"] == 0 and rep["velocity_limit_violations"] == 0, rep
    assert np.all(res.q >= p.q_min) and np.all(res.q <= p.q_max)
    # the foot really drove the instrument: every RCM coordinate moved
    span = res.r.max(axis=0) - res.r.min(axis=0)
    assert np.all(span > [0.05, 0.05, 0.005, 0.05]), span
    assert (~res.hold).mean() > 0.5

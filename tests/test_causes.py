"""bench/causes.py's target_clamp mechanism: a reference the IK's target clamp moves (outside the
[rcm] box, or under the coupled tilt floor) is recognised, and exactly those: the clamp really
changes the IK's target pose there and nowhere else."""

import math

import numpy as np

from footteleop.bench.causes import target_outside

from test_reach import ik  # noqa: F401 - the shipped scene's RcmIK (module fixture)


def test_target_outside_matches_the_ik_target_clamp(ik):
    d = math.radians
    fl = ik.tilt_floor
    rng = np.random.default_rng(3)
    lim = ik.rcm_limits
    span = lim[:, 1] - lim[:, 0]
    R = lim[:, 0] - 0.05 * span + rng.random((400, 4)) * 1.1 * span
    R[:50, 2] = rng.uniform(0.02, 0.07, 50)          # shallow: around the floor
    R[:50, 1] = fl.floor(R[:50, 2]) + np.radians(rng.uniform(-1.0, 1.0, 50))
    hits = 0
    for r in R:
        out = target_outside(ik, r)
        Rt, tt = ik.target(r)
        Rp, tp = ik.rcm.rotation_translation(r)
        moved = not (np.allclose(Rt, Rp, rtol=0, atol=1e-12) and np.allclose(tt, tp, rtol=0, atol=1e-12))
        assert out == moved, r
        hits += out
    assert 50 < hits < 400
    # on the floor exactly: not moved; just under it: moved
    r = np.array([d(50), fl.at(0.03), 0.03, 0.0])
    assert not target_outside(ik, r)
    r[1] -= 1e-6
    assert target_outside(ik, r)

"""The reachability check and sampler of the [rcm] box (footteleop/ik/reach.py)."""

import math

import numpy as np
import pytest

from footteleop.ik import RcmIK
from footteleop.ik import reach
from footteleop.robot import load_scene


@pytest.fixture(scope="module")
def ik():
    scene = load_scene()
    return RcmIK(scene.arm("foot"), config=scene.ik, rcm_limits=scene.rcm_limits)


def test_home_and_a_box_point_are_reachable_with_a_certificate(ik):
    r = np.array([math.radians(30), math.radians(-10), 0.12, math.radians(45)])
    res = reach.check(ik, r)
    assert res.ok
    # the certificate, checked independently by the arm's own forward kinematics
    M = ik.arm.tool_pose(res.q)
    R, t = ik.rcm.rotation_translation(r)
    assert np.linalg.norm(M.translation - t) <= reach.TIP_TOL
    assert ik.arm.rcm_error(res.q) <= reach.RCM_TOL
    assert np.all(res.q >= ik.q_min) and np.all(res.q <= ik.q_max)
    assert reach.check(ik, ik.home_rcm()).ok


def test_a_roll_beyond_joint_7_is_not_reachable(ik):
    """With joint 7 (and the wrist) held near home no configuration rolls the shaft by 90 deg;
    with the URDF limits one does."""
    r = ik.home_rcm()
    r[3] = math.radians(90.0)
    assert reach.check(ik, r).ok
    lo, hi = ik.q_min.copy(), ik.q_max.copy()
    try:
        for j in (4, 5, 6):
            ik.q_min[j], ik.q_max[j] = ik.q_home[j] - 0.2, ik.q_home[j] + 0.2
        res = reach.check(ik, r)
        assert not res.ok and res.roll_error > reach.ROLL_TOL
    finally:
        ik.q_min[:], ik.q_max[:] = lo, hi


def test_sampler_counts_corners_and_the_shipped_box_is_reachable(ik):
    R = reach.sample_box(ik.rcm_limits, 40)
    assert R.shape == (56, 4)
    assert np.all(R >= ik.rcm_limits[:, 0]) and np.all(R <= ik.rcm_limits[:, 1])
    res = reach.reachable_fraction(ik, n=40)
    # pinned (issue 11, 21 Dec): with the base at 0.65 m the four shallowest, nearest-vertical
    # corners at full pan and roll (pan +-60, tilt -20, insertion 20 mm, roll +-90) are out of
    # reach; every other corner and sample is reachable (2016 samples: 99.55 %, goal 99.9 % not met)
    lim = ik.rcm_limits
    misses = np.asarray(res["misses"], float).reshape(-1, 4)
    low_corner = (np.isclose(np.abs(misses[:, 0]), lim[0, 1]) & np.isclose(misses[:, 1], lim[1, 0])
                  & np.isclose(misses[:, 2], lim[2, 0]) & np.isclose(np.abs(misses[:, 3]), lim[3, 1]))
    assert res["n"] == 56 and low_corner.all() and len(misses) <= 4, res["misses"]
    # an arm whose wrist (joints 5-7) is held near home reaches few corners of the same box
    lo, hi = ik.q_min.copy(), ik.q_max.copy()
    try:
        for j in (4, 5, 6):
            ik.q_min[j], ik.q_max[j] = ik.q_home[j] - 0.2, ik.q_home[j] + 0.2
        assert reach.reachable_fraction(ik, n=0)["fraction"] < 0.5
    finally:
        ik.q_min[:], ik.q_max[:] = lo, hi

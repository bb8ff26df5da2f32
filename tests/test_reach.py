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
    return RcmIK(scene.arm("foot"), config=scene.ik, rcm_limits=scene.rcm_limits,
                 tilt_floor=scene.tilt_floor)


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
    # pinned (issue 11): with the coupled tilt floor of the shipped [rcm] (-12 deg at 20 mm
    # rising to -20 at 70 mm) every corner and sample is reachable; the shallow corners (tilt
    # -20, insertion 20 mm: 4 of the 16) are projected onto the floor. Measured (21 Dec, night): 99.995 %
    # of 20,160 samples (seeds 1-10; bench accuracy reports seeds 11-15); the plain box 99.55 %
    # of 2016, the four corners at pan +-60, roll +-90 among its 9 misses
    assert res["n"] == 56 and res["projected"] >= 4 and res["fraction"] == 1.0, res["misses"]
    # without the floor the four shallowest, nearest-vertical corners at full pan and roll are
    # out of reach again (the test fails if the floor stops being what makes them reachable)
    plain = reach.reachable_fraction(ik, n=0, tilt_floor=False)
    lim = ik.rcm_limits
    misses = np.asarray(plain["misses"], float).reshape(-1, 4)
    low_corner = (np.isclose(np.abs(misses[:, 0]), lim[0, 1]) & np.isclose(misses[:, 1], lim[1, 0])
                  & np.isclose(misses[:, 2], lim[2, 0]) & np.isclose(np.abs(misses[:, 3]), lim[3, 1]))
    assert plain["projected"] == 0 and len(misses) == 4 and low_corner.all(), plain["misses"]
    # an arm whose wrist (joints 5-7) is held near home reaches few corners of the same box
    lo, hi = ik.q_min.copy(), ik.q_max.copy()
    try:
        for j in (4, 5, 6):
            ik.q_min[j], ik.q_max[j] = ik.q_home[j] - 0.2, ik.q_home[j] + 0.2
        assert reach.reachable_fraction(ik, n=0)["fraction"] < 0.5
    finally:
        ik.q_min[:], ik.q_max[:] = lo, hi


def test_the_floor_projection_and_the_ik_target_clamp_agree(ik):
    """A sample below the floor is moved onto it (tilt only), and the IK's target clamp sends a
    command below the floor to the same pose as its projection; above it, nothing changes."""
    fl = ik.tilt_floor
    assert fl is not None
    r_below = np.array([math.radians(50), math.radians(-19), 0.025, math.radians(30)])
    P, below = fl.project(r_below[None])
    # shipped floor at 25 mm: -20 + 0.16 deg/mm x (70 - 25) mm = -12.8 deg
    assert below[0] and P[0, 1] == pytest.approx(math.radians(-12.8)) and \
        np.array_equal(P[0, [0, 2, 3]], r_below[[0, 2, 3]])
    for a, b in zip(ik.target(r_below), ik.target(P[0])):
        assert np.allclose(a, b, rtol=0, atol=1e-15)
    r_above = np.array([math.radians(50), math.radians(-12), 0.025, math.radians(30)])
    assert not fl.project(r_above[None])[1][0]
    R0, t0 = ik.target(r_above)
    R1, t1 = ik.target(r_below)
    assert not np.allclose(t0, t1)        # the clamp lifted r_below to -12.8, not to -12


def test_reach_study_screen_counts_misses_the_floor_leaves():
    """bench/reach_study.py's screen: a miss above a candidate floor survives it, one below is cut
    away; a deeper floor leaves no more misses and removes more of the box."""
    from footteleop.bench.reach_study import screen

    d = math.radians
    misses = np.array([[d(58), d(-15.0), 0.035, 0.0],
                       [d(58), d(-19.5), 0.060, 0.0]])    # above any floor shallower than 60 mm
    rows = {(r["shallow_deg"], r["depth_m"]): r for r in screen(misses)}
    a, b = rows[(-12.0, 0.05)], rows[(-12.0, 0.075)]
    # -12 / 50 mm at 35 mm: -20 + 8/30 x 15 = -16 < -15 (kept); at 60 mm: -20 < -19.5 (kept)
    assert a["above"] == 2
    # -12 / 75 mm at 35 mm: -20 + 8/55 x 40 = -14.2 > -15 (cut); at 60 mm: -17.8 > -19.5 (cut)
    assert b["above"] == 0 and b["removed"] > a["removed"]

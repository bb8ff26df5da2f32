"""RCM coordinates and the RcmIK step: tracking, limits, singularities, batch = loop."""

import numpy as np
import pinocchio as pin
import pytest

from footteleop.ik import RcmFrame, RcmIK, pose_to_rcm, rcm_to_pose
from footteleop.robot import load_scene


@pytest.fixture(scope="module")
def scene():
    return load_scene()


@pytest.fixture(scope="module")
def foot(scene):
    return scene.arm("foot")


def _ik(scene, arm, **kw):
    return RcmIK(arm, config=scene.ik, **kw)


def test_rcm_round_trip(foot):
    ref = foot.tool_pose(foot.q_home)
    rng = np.random.default_rng(0)
    F = RcmFrame(foot.trocar, ref.rotation)
    for _ in range(200):
        r = np.array([rng.uniform(-3, 3), rng.uniform(-0.5, 0.5), rng.uniform(-0.1, 0.3), rng.uniform(-3, 3)])
        P = rcm_to_pose(foot.trocar, r, ref)
        # the tip is on the shaft line through the trocar, at the given depth
        d = P.rotation[:, 2]
        assert np.allclose(P.translation, foot.trocar + r[2] * d)
        assert np.allclose(pose_to_rcm(foot.trocar, P, ref), r, atol=1e-9)
        assert np.allclose(F.from_pose(F.to_pose(r)), r, atol=1e-9)
    # tilt + moves the shaft away from vertical, pan turns it about world z
    d0 = ref.rotation[:, 2]
    d1 = rcm_to_pose(foot.trocar, [0, 0.1, 0.1, 0], ref).rotation[:, 2]
    assert np.arccos(-d1[2]) == pytest.approx(np.arccos(-d0[2]) + 0.1)
    d2 = rcm_to_pose(foot.trocar, [0.2, 0, 0.1, 0], ref).rotation[:, 2]
    assert d2[2] == pytest.approx(d0[2])
    turn = np.arctan2(d2[1], d2[0]) - np.arctan2(d0[1], d0[0])
    assert np.angle(np.exp(1j * turn)) == pytest.approx(0.2)     # wrapped to (-pi, pi]


def test_home_is_r_zero(scene, foot):
    ik = _ik(scene, foot)
    assert np.allclose(ik.home_rcm(), [0, 0, foot.home_insertion, 0], atol=1e-5)


def _smooth(r0, n, dt=1e-3):
    t = np.arange(n) * dt
    r = np.tile(r0, (n, 1))
    # all four at once, peak rates inside the [trajectory] limits (30 deg/s, 5 cm/s, 90 deg/s)
    r[:, 0] += 0.3 * np.sin(2 * np.pi * 0.25 * t)         # pan +-17 deg, 27 deg/s peak
    r[:, 1] += 0.25 * np.sin(2 * np.pi * 0.15 * t) ** 2   # tilt 0..14 deg
    r[:, 2] += 0.03 * np.sin(2 * np.pi * 0.25 * t)        # insertion +-3 cm, 4.7 cm/s peak
    r[:, 3] += 0.8 * np.sin(2 * np.pi * 0.15 * t)         # roll +-46 deg, 43 deg/s peak
    return r


@pytest.mark.parametrize("name", ["foot", "left"])
def test_tracks_smooth_rcm_trajectory(scene, name):
    arm = scene.arm(name)
    ik = _ik(scene, arm, rcm_limits=scene.rcm_limits)
    targets = _smooth(ik.home_rcm(), 3000)
    out = ik.run(arm.q_home, targets)
    rcm_after, tip_after = [], []
    for q, r in zip(out.q, targets):               # errors of the new q against its target
        M = arm.tool_pose(q)
        R, t = ik.target(r)
        tip_after.append(np.linalg.norm(M.translation - t))
        rcm_after.append(arm.rcm_error(q))
    assert max(rcm_after) < 0.5e-3
    assert np.percentile(tip_after, 99) < 1e-3
    assert out.rcm_error.max() < 0.5e-3 and np.percentile(out.tip_error, 99) < 1e-3


def _adversarial(r0, n, rng):
    """Piecewise targets that jump far outside the reachable set (synthetic)."""
    r = np.empty((n, 4))
    i = 0
    while i < n:
        k = int(rng.integers(50, 600))
        kind = rng.integers(0, 4)
        if kind == 0:   # anywhere, far outside
            v = r0 + rng.uniform([-3, -1.5, -0.3, -6], [3, 1.5, 0.8, 6])
        elif kind == 1:  # insertion pushed past its range for seconds
            v = r0 + np.array([0, 0, rng.choice([-0.5, 1.0]), 0])
            k = 2000
        elif kind == 2:  # straight down through the pan/tilt singularity and beyond
            v = r0 + np.array([rng.uniform(-3, 3), -np.radians(35) - rng.uniform(0, 0.3), 0.1, 0])
        else:           # per-cycle noise around home
            v = r0 + rng.normal(0, 0.3, 4)
        r[i:i + k] = v
        if kind == 3:
            r[i:i + k] += rng.normal(0, 0.2, (min(k, n - i), 4))[: min(k, n - i)]
        i += k
    return r


def test_limits_never_exceeded_under_adversarial_targets(scene, foot):
    rng = np.random.default_rng(4)
    ik = _ik(scene, foot)                          # no clamp of r: targets really are unreachable
    targets = _adversarial(ik.home_rcm(), 10_000, rng)
    out = ik.run(foot.q_home, targets)
    assert np.all(np.isfinite(out.q))
    assert np.all(out.q >= foot.q_min) and np.all(out.q <= foot.q_max)
    vmax = foot.v_max * ik.dt
    assert np.all(np.abs(out.dq) <= vmax * (1 + 1e-12))
    assert out.limited.any()                       # the test did push into the limits
    # even with impossible targets the RCM weight keeps the shaft near the trocar
    assert out.rcm_error.max() < 0.5e-3


def test_limits_hold_from_a_start_at_the_limit(scene, foot):
    ik = _ik(scene, foot)
    q0 = foot.q_home.copy()
    q0[3] = foot.q_max[3]                          # elbow exactly at its upper limit
    targets = np.tile(ik.home_rcm() + [0, 0, 0.5, 0], (500, 1))
    out = ik.run(q0, targets)
    assert np.all(out.q >= foot.q_min) and np.all(out.q <= foot.q_max)
    assert np.all(np.abs(out.dq) <= foot.v_max * ik.dt * (1 + 1e-12))


def test_pose_targets_and_r_targets_agree(scene, foot):
    ik = _ik(scene, foot)
    r = ik.home_rcm() + [0.05, 0.02, 0.01, 0.1]
    a = ik.step(foot.q_home, r)
    b = ik.step(foot.q_home, ik.rcm.to_pose(r))
    assert np.array_equal(a.q, b.q)


def test_batch_equals_loop(scene, foot):
    ik = _ik(scene, foot, rcm_limits=scene.rcm_limits)
    targets = _adversarial(ik.home_rcm(), 1500, np.random.default_rng(1))
    out = ik.run(foot.q_home, targets)
    q = foot.q_home.copy()
    for i, r in enumerate(targets):
        res = ik.step(q, r)
        q = res.q
        assert np.array_equal(q, out.q[i]) and res.rcm_error == out.rcm_error[i]
        assert res.limited == out.limited[i] and res.scale == out.scale[i]


def test_smooth_slowdown_near_singularity(scene, foot):
    """Configurations along a path into an elbow singularity, same Cartesian command at each."""
    ik = _ik(scene, foot)
    q_sing = foot.q_home.copy()
    q_sing[3] = -0.5                               # about 40 x the home condition number
    lam = np.linspace(0.0, 1.0, 1000)
    scales, speeds, manips = [], [], []
    for l in lam:
        q = foot.q_home + l * (q_sing - foot.q_home)
        M = foot.tool_pose(q)
        target = pin.SE3(M.rotation, M.translation + np.array([0.002, 0.0, 0.0]))
        res = ik.step(q, target)
        scales.append(res.scale)
        manips.append(res.manipulability)
        speeds.append(np.abs(res.dq).max())
        assert np.all(np.abs(res.dq) <= foot.v_max * ik.dt * (1 + 1e-12))
    scales, manips = np.array(scales), np.array(manips)
    assert scales[0] == 1.0 and scales[-1] < 0.3    # slowed down near the singularity
    assert np.max(np.abs(np.diff(scales))) < 0.05   # gradually, no jump
    assert manips[0] == pytest.approx(1.0) and manips[-1] < 0.1
    # bounded: the joint step near the singularity stays of the order of the one at home
    assert max(speeds[-20:]) <= 2.0 * max(speeds[:20]) + 1e-12


def test_roll_yields_before_tip_when_joint7_is_pinned(scene, foot):
    """At pan -33 deg joint 7 carries pan and roll; asking for more roll than it has left must
    not cost tip accuracy (roll is one priority level below RCM + tip; synthetic targets)."""
    # joint 7 is centred at home (q7 = 0) and the shipped [rcm] roll box (+-90 deg) is what the
    # arm reaches: widen the roll limits here so that the push can run joint 7 to its limit
    lim = np.array(scene.rcm_limits, float)
    lim[3] = np.radians([-200.0, 200.0])
    ik = _ik(scene, foot, rcm_limits=lim)
    r0 = ik.home_rcm()
    goal = np.array([np.radians(-33), 0.0, 0.171, np.radians(95)])
    a = 0.5 - 0.5 * np.cos(np.pi * np.arange(2000) / 2000)
    approach = r0 + a[:, None] * (goal - r0)
    out = ik.run(foot.q_home, approach)
    q = out.q[-1]
    assert out.tip_error.max() < 1e-3
    # roll steps to 180 deg (beyond joint 7 on this branch) while the tip moves 5 mm deeper
    push = np.tile(goal, (1500, 1))
    push[:, 3] = np.radians(180)
    push[:, 2] += np.linspace(0.0, 0.005, 1500)
    out = ik.run(q, push)
    assert np.all(out.q >= foot.q_min) and np.all(out.q <= foot.q_max)
    assert np.all(np.abs(out.dq) <= foot.v_max * ik.dt * (1 + 1e-12))
    assert out.q[:, 6].max() >= ik.q_hi[6] - 1e-9        # joint 7 did reach its limit
    assert out.roll_error[200] > np.radians(5)          # the roll is what lags ...
    assert out.tip_error.max() < 1e-3                    # ... not the tip
    assert out.rcm_error.max() < 0.5e-3

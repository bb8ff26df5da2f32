"""Device beyond the boundary: saturation, rising isometric force, modes, batch = loop, bad input."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from footteleop.device import FootInterface, ModeState
from footteleop.errors import ForceError, KinematicsError

DEV = FootInterface.default()
WS = DEV.workspace


def intents(n, seed=0, scale=1.6):
    return np.random.default_rng(seed).uniform(-scale, scale, (n, 4)) * WS


@pytest.mark.parametrize("dof,sign", [(j, s) for j in range(4) for s in (1, -1)])
def test_boundary_pose_saturates_force_keeps_rising(dof, sign):
    over = np.linspace(0.0, 1.0, 21)
    P = np.zeros((21, 4))
    stop = DEV.saturate(*(sign * 2 * WS * np.eye(4)[dof]))[dof]  # where this axis stops
    P[:, dof] = stop + sign * over * WS[dof]
    F = DEV.forces_from_intent_batch(P)
    pose = DEV.pose_from_forces_batch(F)
    np.testing.assert_allclose(pose, np.tile(pose[0], (21, 1)), atol=1e-12)  # pose stays put
    np.testing.assert_allclose(pose[0, dof], stop, atol=1e-12)
    assert abs(abs(stop) - WS[dof]) < 0.01 * WS[dof]  # stops at the paper's workspace limit
    load = F.max(axis=1)
    assert np.all(np.diff(load) > 0)  # the loaded cell keeps rising with the push
    M = DEV.modes_batch(F)
    assert np.all(M.isometric[:, dof])
    others = np.delete(np.arange(4), dof)
    assert not M.isometric[:, others].any()
    ex = M.excess[:, dof] * sign
    assert ex[0] == pytest.approx(0, abs=1e-9) and np.all(np.diff(ex) > 0)
    np.testing.assert_allclose(M.excess[:, others], 0, atol=1e-9)


def test_excess_equals_push_times_overshoot():
    P = intents(3000, seed=2)
    w = DEV._push(None)
    S = DEV.saturate_batch(P)
    M = DEV.modes_batch(DEV.forces_from_intent_batch(P))
    np.testing.assert_allclose(M.excess, w * (P - S), atol=1e-9)
    np.testing.assert_allclose(M.pose, S, atol=1e-9)
    # inside the workspace the intent is reached and the device is elastic
    inside = DEV._reachable(P)
    np.testing.assert_allclose(S[inside], P[inside], atol=0)
    clear = DEV.inverse_kinematics_batch(P[:, :3]).max(axis=1) - DEV.max_lengths.max() < -5e-4
    clear &= np.abs(P[:, 3]) < 0.99 * WS[3]
    assert clear[inside].sum() > 100
    assert not M.isometric[inside & clear].any()
    assert M.isometric[~inside].any(axis=1).all()


def test_saturated_pose_is_the_weighted_projection():
    """KKT check: no reachable point nearer (in the push metric) than the saturated pose."""
    rng = np.random.default_rng(5)
    w = DEV._push(None)[:3]
    for q in intents(20, seed=7)[:, :3]:
        s = DEV.saturate(*q, 0.0)[:3]
        d0 = np.sum(w * (s - q) ** 2)
        cand = s + rng.normal(0, 1, (2000, 3)) * WS[:3] * 0.05
        ok = DEV._reachable(np.column_stack([cand, np.zeros(len(cand))]))
        assert np.all(np.sum(w * (cand[ok] - q) ** 2, axis=1) >= d0 - 1e-12)


def test_excess_continuous_across_the_boundary():
    t = np.linspace(0.5, 1.5, 2001)[:, None]
    direction = np.array([0.6, -0.5, 0.7, -0.4]) * WS
    M = DEV.modes_batch(DEV.forces_from_intent_batch(t * direction))
    assert np.abs(np.diff(M.excess, axis=0)).max() < 0.05
    assert np.abs(np.diff(M.pose, axis=0)).max() < 1e-3 * WS.max()


def test_batches_equal_loops():
    P = intents(200, seed=3)
    F = DEV.forces_from_intent_batch(P)
    np.testing.assert_array_equal(F, np.array([DEV.forces_from_intent(*p) for p in P]))
    np.testing.assert_array_equal(DEV.saturate_batch(P), np.array([DEV.saturate(*p) for p in P]))
    # single forms run in Python floats (device/fast.py): batch row up to ~1 ulp, flags exactly
    single = np.array([DEV.pose_from_forces(f) for f in F])
    np.testing.assert_allclose(single, DEV.pose_from_forces_batch(F), atol=1e-12, rtol=0)
    M = DEV.modes_batch(F)
    for i, f in enumerate(F):
        m = DEV.modes(f)
        assert isinstance(m, ModeState)
        np.testing.assert_allclose(m.pose, M.pose[i], atol=1e-12, rtol=0)
        np.testing.assert_allclose(m.excess, M.excess[i], atol=1e-12, rtol=0)
        np.testing.assert_array_equal(m.isometric, M.isometric[i])
        np.testing.assert_array_equal(m.bottomed, M.bottomed[i])


@settings(max_examples=100, deadline=None)
@given(*[st.floats(-2.0, 2.0) for _ in range(4)])
def test_intent_round_trip(ux, uy, up, ut):
    P = np.array([ux, uy, up, ut]) * WS
    f = DEV.forces_from_intent(*P)
    assert np.all(f >= 0)
    s = DEV.saturate(*P)
    assert DEV.reachable(*s)
    np.testing.assert_allclose(DEV.pose_from_forces(f), s, atol=1e-9)


def test_push_stiffness_scales_the_isometric_force():
    q = (0.03, 0, 0, 0)
    f1 = DEV.forces_from_intent(*q, push_stiffness=1000.0)
    f2 = DEV.forces_from_intent(*q, push_stiffness=2000.0)
    fb = DEV.bottom_forces
    # 1 cm overshoot, shared by springs 4 and 6: 1000 N/m * 0.01 m / 2 = 5 N each
    np.testing.assert_allclose(f1[[3, 5]] - fb[[3, 5]], 5.0, atol=1e-9)
    np.testing.assert_allclose(f2[[3, 5]] - fb[[3, 5]], 10.0, atol=1e-9)
    with pytest.raises(KinematicsError, match="push_stiffness"):
        DEV.forces_from_intent(*q, push_stiffness=-1.0)


def test_elastic_inside():
    m = DEV.modes(DEV.forces_from_pose(0.005, -0.01, 0.05, 0.03))
    assert not m.isometric.any() and np.all(m.excess == 0)


@pytest.mark.parametrize(
    "forces,match",
    [
        (np.full(7, 5.6), "shape"),
        (np.full((2, 3), 5.6), "shape"),
        (np.array([np.nan] + [5.6] * 5 + [0, 0]), "non-finite"),
        (np.array([np.inf] + [5.6] * 5 + [0, 0]), "non-finite"),
        (np.array([5.6] * 5 + [-3.0, 0, 0]), "below"),
        (np.array([5.6] * 6 + [0, 1e4]), "exceeds"),
        (np.array([5600.0] * 6 + [0, 0]), "exceeds"),
    ],
)
def test_bad_forces(forces, match):
    for fn in (DEV.pose_from_forces, DEV.modes):
        with pytest.raises(ForceError, match=match):
            fn(forces)


def test_bad_batches_and_poses():
    with pytest.raises(ForceError):
        DEV.pose_from_forces_batch(np.zeros(8))
    with pytest.raises(ForceError):
        DEV.pose_from_forces(np.zeros((2, 8)))
    with pytest.raises(KinematicsError, match="non-finite"):
        DEV.forces_from_pose(np.nan, 0, 0, 0)
    with pytest.raises(KinematicsError, match="non-finite"):
        DEV.forces_from_intent(0, np.inf, 0, 0)
    with pytest.raises(KinematicsError, match="shape"):
        DEV.forces_from_intent_batch(np.zeros((3, 3)))
    with pytest.raises(KinematicsError, match="outside the workspace"):
        DEV.forces_from_pose(0.021, 0, 0, 0)
    with pytest.raises(KinematicsError, match="outside the workspace"):
        DEV.forces_from_pose(0, 0, 0, np.radians(11))


def test_forces_no_pose_can_produce():
    """Springs 1 and 2 both far compressed: no pose lengthens both front and back guides."""
    f = DEV.home_forces.copy()
    f[0] = f[1] = 9.0
    with pytest.raises(KinematicsError, match="no pose"):
        DEV.pose_from_forces(f)
    single = str(pytest.raises(KinematicsError, DEV.pose_from_forces, f).value)
    assert "\n" not in single

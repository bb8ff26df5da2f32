"""The compiled capsule endpoints (footteleop.robot.kernel) against the reference form
(``ArmBodies._update_reference``: Pinocchio's forward kinematics and NumPy): the same endpoints,
velocities and motion bounds to 1e-12 m on random walks with jumps; chains the kernel does not
handle keep the reference form."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from footteleop.robot import load_scene
from footteleop.robot.collision import ArmBodies
from footteleop.robot.kernel import ENDPOINTS, chain_tables

pytestmark = pytest.mark.skipif(ENDPOINTS is None, reason="numba missing")


@pytest.fixture(scope="module")
def scene():
    return load_scene()


def _pair(arm):
    fast, ref = ArmBodies(arm), ArmBodies(arm)
    ref.compiled = False
    return fast, ref


@pytest.mark.parametrize("name", ["left", "right", "foot"])
def test_compiled_endpoints_match_the_reference(scene, name):
    arm = scene.arm(name)
    fast, ref = _pair(arm)
    assert fast.compiled
    rng = np.random.default_rng(7)
    q = arm.q_home.copy()
    t = 0.0
    for k in range(400):
        q = q + (rng.uniform(-2.0, 2.0, q.size) if k % 37 == 0 else 0.01 * rng.standard_normal(q.size))
        # every fifth update without a time: the velocities must stay as they were
        t = t + 1e-3
        tt = None if k % 5 == 3 else t
        fast.update(q, tt)
        ref.update(q, tt)
        np.testing.assert_allclose(fast._P, ref._P, rtol=0, atol=1e-12)
        np.testing.assert_allclose(fast._V, ref._V, rtol=0, atol=1e-9)   # m/s: D / 1 ms
        np.testing.assert_allclose(fast.moved_caps, ref.moved_caps, rtol=0, atol=1e-12)
        assert abs(fast.moved - ref.moved) < 1e-12
        assert fast.Al == fast._P[:10].tolist() and fast.VBl == fast._V[10:].tolist()
    assert fast.moved > 1.0          # the jumps moved it far: the bounds did accumulate


def test_kernel_forward_kinematics_matches_pinocchio(scene):
    arm = scene.arm("right")
    m, d = arm.model, arm.model.createData()
    b = ArmBodies(arm)
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = rng.uniform(-np.pi, np.pi, m.nq)
        b.update(q)
        pin.forwardKinematics(m, d, q)
        for j in range(m.njoints):
            np.testing.assert_allclose(b._Ro[j].reshape(3, 3), d.oMi[j].rotation, atol=1e-12)
            np.testing.assert_allclose(b._po[j], d.oMi[j].translation, atol=1e-12)


@pytest.mark.parametrize("axis", ["X", "Y", "Z"])
def test_each_revolute_axis(axis):
    m = pin.Model()
    parent = 0
    rng = np.random.default_rng(1)
    for i in range(3):
        M = pin.SE3(pin.exp3(rng.standard_normal(3)), rng.standard_normal(3))
        joint = getattr(pin, f"JointModelR{axis}")()
        parent = m.addJoint(parent, joint, M, f"j{i}")
    d = m.createData()
    chain, place = chain_tables(m)
    Ro, po = np.zeros((m.njoints, 9)), np.zeros((m.njoints, 3))
    L = np.array([[0.1, -0.2, 0.3], [0.0, 0.0, 0.0]])
    P, V, mc = np.zeros((2, 3)), np.zeros((2, 3)), np.zeros(1)
    q = rng.uniform(-3, 3, m.nq)
    ENDPOINTS(q, chain, place, L, np.array([3, 3], np.int64), P, V, mc, 0.0, Ro, po)
    pin.forwardKinematics(m, d, q)
    np.testing.assert_allclose(P[0], d.oMi[3].act(L[0]), atol=1e-12)
    np.testing.assert_allclose(P[1], d.oMi[3].translation, atol=1e-12)


def test_other_joint_types_keep_the_reference_form():
    m = pin.Model()
    m.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "r")
    assert chain_tables(m) is not None
    m.addJoint(1, pin.JointModelPZ(), pin.SE3.Identity(), "p")
    assert chain_tables(m) is None

"""Single-sample path (device/fast.py) == batch row: poses, flags, excess, errors; synthetic readings."""

import dataclasses

import numpy as np
import pytest

from footteleop.device import FootInterface, ModesScratch
from footteleop.errors import ForceError, KinematicsError

DEV = FootInterface.default()
WS = DEV.workspace


def readings(dev, n, seed, scale=1.6, noise=0.0):
    """Synthetic readings for intents uniform in scale x the paper's box (~half beyond the boundary)."""
    rng = np.random.default_rng(seed)
    F = dev.forces_from_intent_batch(rng.uniform(-scale, scale, (n, 4)) * WS)
    if noise:
        F = np.maximum(F + rng.normal(0.0, noise, F.shape), 0.0)
    return F


def axis_pushes():
    """Pure pushes along +-each DOF from inside to 1 workspace beyond the stop (both modes, the edge)."""
    t = np.linspace(0.0, 2.0, 41)[:, None]
    P = np.concatenate([s * t * WS * np.eye(4)[j] for j in range(4) for s in (1, -1)])
    return DEV.forces_from_intent_batch(P)


def assert_single_equals_batch(dev, F):
    """Every row: single == batch row (1e-12, flags exact), or both raise the same KinematicsError."""
    ok = np.ones(len(F), dtype=bool)
    for i, f in enumerate(F):
        try:
            dev.pose_from_forces(f)
        except KinematicsError as e:
            ok[i] = False
            with pytest.raises(KinematicsError) as batch:
                dev.pose_from_forces_batch(f[None])
            assert str(batch.value) == str(e)
            with pytest.raises(KinematicsError):
                dev.modes(f)
    F = F[ok]
    P = dev.pose_from_forces_batch(F)
    M = dev.modes_batch(F)
    Mrow = [dev.modes_batch(f[None]) for f in F[:50]]  # the batch form on one row, as before
    for i, f in enumerate(F):
        np.testing.assert_allclose(dev.pose_from_forces(f), P[i], atol=1e-12, rtol=0)
        m = dev.modes(f)
        np.testing.assert_allclose(m.pose, M.pose[i], atol=1e-12, rtol=0)
        np.testing.assert_allclose(m.excess, M.excess[i], atol=1e-12, rtol=0)
        np.testing.assert_array_equal(m.isometric, M.isometric[i])
        np.testing.assert_array_equal(m.bottomed, M.bottomed[i])
        assert m.pose.shape == (4,) and m.isometric.dtype == bool and m.bottomed.shape == (6,)
        if i < len(Mrow):
            np.testing.assert_allclose(m.excess, Mrow[i].excess[0], atol=1e-12, rtol=0)
            np.testing.assert_array_equal(m.isometric, Mrow[i].isometric[0])
    return M, ok


@pytest.mark.parametrize("noise", [0.0, 0.02, 0.1, 0.3])
def test_single_equals_batch_inside_and_beyond(noise):
    F = readings(DEV, 2000, seed=11, noise=noise)
    M, ok = assert_single_equals_batch(DEV, F)
    assert ok.sum() > 500  # at 0.3 N noise most readings have no pose within 1 mm (both forms raise)
    iso = M.isometric
    # the sample covers both modes on every DOF, else the test would prove little
    assert iso.any(axis=0).all() and (~iso).any(axis=0).all()
    assert (M.excess != 0).any(axis=0).all()


def test_single_equals_batch_axis_pushes_and_home():
    F = np.vstack([axis_pushes(), DEV.home_forces])
    M, ok = assert_single_equals_batch(DEV, F)
    assert ok.all() and M.isometric.any() and not M.isometric[-1].any()


def test_noisy_readings_take_gauss_newton():
    """With noise the six lengths are inconsistent: auto refines the closed form (residual > 1e-12 m)."""
    from footteleop.device import kinematics as kin

    F = readings(DEV, 200, seed=4, scale=0.8, noise=0.02)
    L = DEV.lengths_from_forces(F)
    X = kin.forward_closed(DEV.layout, L)
    res = np.abs(kin.inverse_kinematics(DEV.base_points, DEV.mobile_points, X) - L).max(axis=1)
    assert np.all(res > 1e-9)
    single = np.array([DEV.pose_from_forces(f)[:3] for f in F])
    assert np.abs(single - X).max() > 1e-7  # refined, not the raw closed form
    np.testing.assert_allclose(single, DEV.pose_from_forces_batch(F)[:, :3], atol=1e-12, rtol=0)


def test_compiled_gauss_newton_equals_its_reference_form():
    """device/kernel.py against SingleSample._gauss_newton_reference on noisy readings inside and
    beyond the boundary, from the closed form and from home (the non-symmetric path)."""
    from footteleop.device.fast import SingleSample

    ss = SingleSample(DEV)
    if ss._gn is None:
        pytest.skip("numba not installed")
    n = 0
    for f in readings(DEV, 300, seed=11, scale=1.4, noise=0.03):
        fl = [float(v) for v in f]
        L = [L0 + min(max((fi - f0) / k, -ss._s0), ss._travel) for (f0, k, L0), fi in zip(ss._hooke, fl)]
        for start in (ss._forward_closed(ss._closed, L), (0.0, 0.0, 0.0)):
            a = ss._gauss_newton(*start, L)
            b = ss._gauss_newton_reference(*start, L)
            np.testing.assert_allclose(a[:4], b[:4], atol=1e-12, rtol=0)
            np.testing.assert_allclose(np.array(a[4]), np.array(b[4]), atol=1e-12, rtol=0)
            n += 1
    assert n == 600


def test_non_symmetric_geometry_uses_numerical():
    cfg = DEV.config
    base = cfg.base_points.copy()
    base[2] += (0.002, -0.001)  # calibrated, asymmetric: no closed form
    dev = FootInterface(dataclasses.replace(cfg, base_points=base))
    assert dev.layout is None
    assert_single_equals_batch(dev, readings(dev, 300, seed=8, scale=0.9, noise=0.02))


def test_out_arguments_overwrite():
    F = readings(DEV, 20, seed=2)
    sc, out = ModesScratch(), np.empty(4)
    for f in F:
        ref = DEV.modes(f)
        got = DEV.modes(f, out=sc)
        assert got is sc.state
        for a, b in ((got.pose, ref.pose), (got.excess, ref.excess), (got.isometric, ref.isometric), (got.bottomed, ref.bottomed)):
            np.testing.assert_array_equal(a, b)
        assert DEV.pose_from_forces(f, out=out) is out
        np.testing.assert_array_equal(out, ref.pose)
    a, b = DEV.modes(F[0]), DEV.modes(F[1])
    assert not np.array_equal(a.pose, b.pose)  # without out= every call gets fresh arrays


def test_other_input_types():
    f = readings(DEV, 5, seed=3)[4]
    ref = DEV.modes(f)
    for g in (list(f), tuple(f), np.ascontiguousarray(np.vstack([f, f])[:, ::1][0])):
        np.testing.assert_array_equal(DEV.pose_from_forces(g), ref.pose)
        np.testing.assert_array_equal(DEV.modes(g).excess, ref.excess)
    fi = np.array([6, 6, 6, 6, 6, 6, 10, 0])  # integer N: inconsistent lengths, no pose within 1 mm
    with pytest.raises(KinematicsError) as single:
        DEV.modes(fi)
    with pytest.raises(KinematicsError) as batch:
        DEV.modes_batch(fi[None])
    assert str(single.value) == str(batch.value)
    strided = np.zeros(16)
    strided[::2] = f
    np.testing.assert_array_equal(DEV.pose_from_forces(strided[::2]), ref.pose)


@pytest.mark.parametrize("i", range(8))
@pytest.mark.parametrize(
    "value,match",
    [(np.nan, "non-finite"), (np.inf, "non-finite"), (-np.inf, "non-finite"), (-0.6, "below"), (250.5, "exceeds")],
)
def test_bad_values_every_cell(i, value, match):
    f = DEV.home_forces.copy()
    f[i] = value
    for fn in (DEV.pose_from_forces, DEV.modes):
        with pytest.raises(ForceError, match=match):
            fn(f)
        with pytest.raises(ForceError, match=match):
            fn(list(f))


def test_bad_shapes_and_limits():
    for fn, name in ((DEV.pose_from_forces, "pose_from_forces"), (DEV.modes, "modes")):
        with pytest.raises(ForceError, match=f"use {name}_batch"):
            fn(np.tile(DEV.home_forces, (1, 1)))
        with pytest.raises(ForceError, match="shape"):
            fn(np.zeros(9))
        with pytest.raises(ForceError, match="shape"):
            fn(5.6)
    edge = DEV.home_forces.copy()
    edge[6] = DEV.config.max_force  # limits are inclusive, as check_forces
    edge[0] = -DEV.config.force_tolerance
    DEV.check_forces(edge)
    with pytest.raises(KinematicsError) as single:
        DEV.pose_from_forces(edge)
    with pytest.raises(KinematicsError) as batch:
        DEV.pose_from_forces_batch(edge[None])
    assert str(single.value) == str(batch.value)


def test_modes_without_pose_gives_the_same_flags_and_excess():
    """pose=False (the control loop's form) skips the FK while no spring is bottomed; the flags
    and the excess equal the full call on readings inside and beyond the boundary."""
    from footteleop.device import FootInterface, ModesScratch

    dev = FootInterface.default()
    rng = np.random.default_rng(7)
    box = dev.workspace
    F = dev.forces_from_intent_batch(rng.uniform(-1.3, 1.3, (400, 4)) * box)
    F = F + rng.normal(0, 0.02, F.shape)
    s = ModesScratch()
    skipped = 0
    for f in F:
        full = dev.modes(f)
        fast = dev.modes(f, out=s, pose=False)
        assert np.array_equal(full.isometric, fast.isometric)
        assert np.array_equal(full.excess, fast.excess)
        skipped += bool(np.isnan(fast.pose[0]))
    assert 0 < skipped < len(F)  # both paths were exercised

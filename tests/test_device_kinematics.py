"""Device kinematics: IK/FK round trips, closed form vs Gauss-Newton, readings <-> pose."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from footteleop.config import load_toml
from footteleop.device import DeviceConfig, FootInterface
from footteleop.errors import KinematicsError
from footteleop.paths import robot_file

DEV = FootInterface.default()
WS = DEV.workspace


def unit():
    return st.floats(-1.0, 1.0, allow_nan=False)


def grid_poses(n=9):
    g = [np.linspace(-w, w, n) for w in WS[:3]]
    return np.stack(np.meshgrid(*g, indexing="ij"), axis=-1).reshape(-1, 3)


def reachable_poses(n, seed=0):
    rng = np.random.default_rng(seed)
    P = rng.uniform(-1, 1, (4 * n, 4)) * WS
    return P[DEV._reachable(P)][:n]


def test_home():
    np.testing.assert_allclose(DEV.home_forces, [5.6] * 6 + [0, 0])
    np.testing.assert_allclose(DEV.forces_from_pose(0, 0, 0, 0), DEV.home_forces, atol=1e-12)
    np.testing.assert_allclose(DEV.pose_from_forces(DEV.home_forces), np.zeros(4), atol=1e-15)
    assert DEV.base_points.shape == DEV.mobile_points.shape == (6, 2)
    np.testing.assert_allclose(DEV.workspace, [0.02, 0.02, np.radians(12.5), np.radians(10)])


def test_fk_of_ik_whole_box_both_methods():
    X = grid_poses(11)
    L = DEV.inverse_kinematics_batch(X)
    for method in ("closed", "numerical", "auto"):
        np.testing.assert_allclose(DEV.forward_kinematics_batch(L, method), X, atol=1e-9, rtol=0)
    err = np.abs(DEV.forward_kinematics_batch(L, "closed") - DEV.forward_kinematics_batch(L, "numerical"))
    assert err.max() < 1e-9


@settings(max_examples=200, deadline=None)
@given(unit(), unit(), unit())
def test_fk_of_ik_hypothesis(ux, uy, up):
    X = np.array([ux, uy, up]) * WS[:3]
    L = DEV.inverse_kinematics(*X)
    for method in ("closed", "numerical"):
        np.testing.assert_allclose(DEV.forward_kinematics(L, method), X, atol=1e-9, rtol=0)


def test_numerical_fk_for_a_calibrated_asymmetric_geometry():
    d = load_toml(robot_file("foot_interface.toml"))
    rng = np.random.default_rng(3)
    d["geometry"]["base_points_cm"] = (np.array(d["geometry"]["base_points_cm"]) + rng.normal(0, 0.3, (6, 2))).tolist()
    dev = FootInterface(DeviceConfig.from_dict(d, "perturbed"))
    assert dev.layout is None
    X = grid_poses(5) * 0.8
    L = dev.inverse_kinematics_batch(X)
    np.testing.assert_allclose(dev.forward_kinematics_batch(L), X, atol=1e-9, rtol=0)
    with pytest.raises(KinematicsError, match="closed form"):
        dev.forward_kinematics(L[0], "closed")


def test_inconsistent_lengths_least_squares_or_error():
    X = np.array([0.01, -0.005, 0.1])
    L = DEV.inverse_kinematics(*X)
    noisy = L + np.array([2, -1, 1, -2, 0.5, 1]) * 1e-5
    got = np.array(DEV.forward_kinematics(noisy, "auto"))
    num = np.array(DEV.forward_kinematics(noisy, "numerical"))
    np.testing.assert_allclose(got, num, atol=1e-12)  # auto refines the closed form to the LSQ fit
    assert np.all(np.abs(got - X) < [1e-4, 1e-4, 1e-3])  # 20 um noise -> < 0.1 mm, < 0.06 deg
    # least squares optimality: gradient of the residual sum of squares is zero
    r = DEV.inverse_kinematics(*got) - noisy
    A = DEV.structure_matrix(*got).T
    assert np.abs(A.T @ r).max() < 1e-12
    with pytest.raises(KinematicsError, match="no pose"):
        DEV.forward_kinematics(L + np.array([0.01, 0, 0, 0, 0, 0]))
    with pytest.raises(KinematicsError):
        DEV.forward_kinematics(np.full(6, 1.0))


@pytest.mark.parametrize(
    "bad",
    [np.zeros(5), np.zeros((2, 6)), np.array([np.nan, 0.05, 0.05, 0.05, 0.05, 0.05]), np.full(6, -0.05), np.full(6, np.inf)],
)
def test_fk_bad_lengths(bad):
    with pytest.raises(KinematicsError):
        DEV.forward_kinematics(bad)


def test_fk_bad_method():
    with pytest.raises(KinematicsError, match="method"):
        DEV.forward_kinematics(DEV.home_lengths, "magic")


@settings(max_examples=200, deadline=None)
@given(unit(), unit(), unit(), unit())
def test_pose_from_forces_of_forces_from_pose(ux, uy, up, ut):
    P = np.array([ux, uy, up, ut]) * WS
    if not DEV.reachable(*P):
        with pytest.raises(KinematicsError, match="outside the workspace"):
            DEV.forces_from_pose(*P)
        return
    f = DEV.forces_from_pose(*P)
    np.testing.assert_allclose(DEV.pose_from_forces(f), P, atol=1e-9, rtol=0)


def test_readings_batch_equals_loop():
    P = reachable_poses(300)
    F = DEV.forces_from_pose_batch(P)
    loop = np.array([DEV.forces_from_pose(*p) for p in P])
    np.testing.assert_array_equal(F, loop)
    back = DEV.pose_from_forces_batch(F)
    # the single form runs in Python floats (device/fast.py): equal to the batch row up to ~1 ulp
    np.testing.assert_allclose(np.array([DEV.pose_from_forces(f) for f in F]), back, atol=1e-12, rtol=0)
    np.testing.assert_allclose(back, P, atol=1e-9, rtol=0)


def test_sign_conventions():
    """x+ compresses the left springs 4, 6; y+ the back spring 2; phi+ (CCW) springs 3, 6; TU cell 7."""
    f0 = DEV.home_forces
    d = DEV.forces_from_pose(0.01, 0, 0, 0) - f0
    assert d[3] > 1 and d[5] > 1 and d[2] < -1 and d[4] < -1
    d = DEV.forces_from_pose(0, 0.01, 0, 0) - f0
    assert d[1] > 1 and d[0] < -1
    d = DEV.forces_from_pose(0, 0, 0.1, 0) - f0
    assert d[2] > 1 and d[5] > 1 and d[3] < -1 and d[4] < -1
    d = DEV.forces_from_pose(0, 0, 0, 0.1) - f0
    assert d[6] > 1 and d[7] == 0
    d = DEV.forces_from_pose(0, 0, 0, -0.1) - f0
    assert d[7] > 1 and d[6] == 0


def test_single_axis_limits_match_the_paper():
    """x, y bottom at exactly 2 cm; yaw at ~12.5 deg (chosen c'), pitch stop 10 deg."""
    assert DEV.reachable(0.02, 0, 0) and not DEV.reachable(0.0201, 0, 0)
    assert DEV.reachable(0, -0.02, 0) and not DEV.reachable(0, -0.0201, 0)
    assert DEV.reachable(0, 0, np.radians(12.5)) and not DEV.reachable(0, 0, np.radians(12.6))
    assert DEV.reachable(0, 0, 0, np.radians(10)) and not DEV.reachable(0, 0, 0, np.radians(10.1))


def test_reachable_set_inside_box_and_springs_never_slack():
    rng = np.random.default_rng(1)
    P = rng.uniform(-1.5, 1.5, (50000, 4)) * WS
    ok = DEV._reachable(P)
    assert np.all(np.abs(P[ok]) <= WS + 1e-12)
    dL = DEV.inverse_kinematics_batch(P[ok, :3]) - DEV.home_lengths
    assert dL.min() > -DEV.config.s0  # every spring keeps contact: readings > 0 (sec. III)


def test_config_errors(tmp_path):
    from footteleop.errors import ConfigError

    d = load_toml(robot_file("foot_interface.toml"))
    d["compression_springs"]["stiffness_n_per_m"] = 2.0  # the Table I typo, 0.02 N/cm
    with pytest.raises(ConfigError, match="pretension"):
        DeviceConfig.from_dict(d, "typo")
    d = load_toml(robot_file("foot_interface.toml"))
    d["geometry"]["base_points_cm"] = [[0, 1]] * 5
    with pytest.raises(ConfigError, match="6"):
        DeviceConfig.from_dict(d, "short")
    p = tmp_path / "x.toml"
    p.write_text("[geometry]\n")
    with pytest.raises(ConfigError, match="missing"):
        FootInterface.from_toml(p)


def _bottomed_residuals(folder, subjects=range(1, 11)):
    """Closure residual and allowed residual (m) of the nominal FK on every sample of the ten
    recordings of a cohort where a spring is bottomed (where the control loop's device stage runs
    the FK, teleop/stages.py ModesStage)."""
    from footteleop.device import kinematics as kin
    from footteleop.device.fast import fk_tolerance
    from pathlib import Path

    import footteleop

    data = Path(footteleop.__file__).parent / "data"
    cfg = DEV.config
    fb = cfg.pretension + cfg.k * cfg.travel - cfg.bottom_tolerance
    R, T = [], []
    for i in subjects:
        from footteleop.recording import read_recording

        F = np.asarray(read_recording(data / folder / f"subject{i:02d}.csv").forces, float)
        F = F[(F[:, :6] >= fb).any(axis=1)]
        L = DEV.lengths_from_forces(F)
        _, res = kin.forward_numerical(DEV.base_points, DEV.mobile_points, L)
        R.append(res)
        T.append(fk_tolerance(cfg, np.abs(L - DEV.home_lengths).max(axis=1)))
    return np.concatenate(R), np.concatenate(T)


def test_a_unit_within_tolerance_is_not_refused_by_the_closure_check():
    """The v2 virtual subjects are read through units with manufacturing tolerances (spring
    rate, hinges, cell gain, cross-talk, friction; docs/subjects.md): the nominal FK does not
    close on their readings. A fixed 1 mm refused 18647 samples of the ten v2 recordings (all
    bottomed); 1 mm + 0.15 x the largest deflection refuses 3 (measured; on the cohort v2
    regenerated on 21 Dec: 18459 and 2 of 46534 bottomed samples), v1 none either way
    (three v1 subjects here; all ten: 0 of 50610 bottomed samples)."""
    for folder, most, subjects in (("subjects", 0, (1, 5, 9)), ("subjects_v2", 10, range(1, 11))):
        res, tol = _bottomed_residuals(folder, subjects)
        print(f"\n{folder}: {len(res)} bottomed samples; refused with 1 mm: "
              f"{int((res > 1e-3).sum())}, with 1 mm + 0.15 x deflection: {int((res > tol).sum())}")
        assert int((res > tol).sum()) <= most
        if folder == "subjects_v2":
            assert int((res > 1e-3).sum()) > 10000          # what the fixed tolerance did


@pytest.mark.parametrize("fault", ["dead", "plus1N", "all_high", "two_high"])
def test_real_faults_are_still_refused_by_the_closure_check(fault):
    f = DEV.home_forces.copy()
    if fault == "dead":
        f[2] = 0.0                     # a dead cell reads 0 N
    elif fault == "plus1N":
        f[0] += 1.0                    # one cell 1 N off (18 % of the pretension)
    elif fault == "all_high":
        f[:6] = 6.0                    # all six 0.4 N high: lengths no rigid pose meets
    else:
        f[0] = f[1] = 9.0
    with pytest.raises(KinematicsError, match="no pose") as single:
        DEV.modes(f)
    with pytest.raises(KinematicsError) as batch:
        DEV.pose_from_forces_batch(f[None])
    assert str(single.value) == str(batch.value)

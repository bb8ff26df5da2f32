"""RcmIK's hot path (floats, preallocated buffers, one 5x5 dposv for three right-hand sides)
against a plain NumPy reference of the three levels in ik/solver.py's docstring, and
``RcmIK.explain`` (the mechanisms the saturation diagnostic counts, footteleop/bench/causes.py)."""

import math

import numpy as np
import pinocchio as pin
import pytest

from footteleop.ik import RcmIK
from footteleop.robot import load_scene


@pytest.fixture(scope="module")
def scene():
    return load_scene()


@pytest.fixture(scope="module")
def foot(scene):
    return scene.arm("foot")


def reference_step(ik, q, r):
    """dq of one unlimited step, written from the docstring's equations (no buffers)."""
    p = ik.params
    Rt, tt = ik.target(r)
    data = ik.model.createData()
    pin.computeJointJacobians(ik.model, data, q)
    M = pin.updateFramePlacement(ik.model, data, ik.frame)
    J = pin.getFrameJacobian(ik.model, data, ik.frame, pin.LOCAL)
    R, t = M.rotation, M.translation
    w = R.T @ (ik.trocar - t)
    ep = R.T @ (tt - t)
    Mr = R.T @ Rt
    eroll = math.atan2(Mr[1, 0] - Mr[0, 1], Mr[0, 0] + Mr[1, 1])
    L = p["singular_length"]
    Js = J * np.array([1, 1, 1, L, L, L])[:, None]
    manip = math.sqrt(np.linalg.det(Js @ Js.T)) / ik.manip_home
    a = min(1.0, max(0.0, (p["manipulability_slow"] - manip) /
                     (p["manipulability_slow"] - p["manipulability_stop"])))
    scale = 1.0 - a * (1.0 - p["min_scale"])
    mu2 = p["damping"] ** 2 + p["singular_damping"] ** 2 * a * a
    wr, wl = p["rcm_weight"], p["roll_length"]
    Jv, Jw = J[:3], J[3:]
    rcm_rows = wr * np.array([Jv[0] + w[2] * Jw[1] - w[1] * Jw[2],
                              Jv[1] + w[0] * Jw[2] - w[2] * Jw[0]])
    J1 = np.vstack([rcm_rows, Jv])
    j2 = wl * Jw[2]
    k = scale * min(1.0, p["max_tip_step"] / np.linalg.norm(ep))
    e1 = np.r_[wr * w[0], wr * w[1], k * ep]
    e2 = wl * scale * float(np.clip(eroll, -p["max_roll_step"], p["max_roll_step"]))
    # level 3: posture toward q_home, the joint-limit push inside the zone, the range cost
    dt, zone = ik.dt, p["limit_zone"]
    ph, pl = ik.q_hi - q, ik.q_lo - q
    g_zone = p["limit_gain"] / zone * (np.maximum(0, pl + zone) - np.maximum(0, zone - ph))
    c = ((ik.q_hi - ik.q_lo) / 2) ** 2
    g = lambda ph, pl: p["range_gain"] * c * (ph + pl) / (ph * pl) ** 2     # noqa: E731
    g_range = g(ph, pl) - g(ik.q_hi - ik.q_home, ik.q_lo - ik.q_home)
    z = dt * (p["posture_gain"] * (ik.q_home - q) + g_zone + g_range)
    A1 = J1 @ J1.T + mu2 * np.eye(5)
    dq1 = z + J1.T @ np.linalg.solve(A1, e1 - J1 @ z)
    jt = j2 - J1.T @ np.linalg.solve(A1, J1 @ j2)
    dqr = jt * (e2 - j2 @ dq1) / (jt @ jt + mu2)
    return dq1 + dqr


def _cases(ik, n, seed, step=0.1, starts=12):
    """(q, r): q on the RCM (reached by the IK from home along a straight move in r), r near the
    pose at q (step x a few mm / mrad: most steps are unlimited)."""
    rng = np.random.default_rng(seed)
    data = ik.model.createData()
    home = ik.home_rcm()
    for i in range(n):
        if i % (n // starts) == 0:
            goal = home + rng.uniform(-1, 1, 4) * np.array([0.6, 0.3, 0.04, 1.0])
            q = ik.run(ik.q_home, np.linspace(home, goal, 1500)).q[-1]
        qi = q + rng.normal(0, 1e-4, ik.nq)
        pin.framesForwardKinematics(ik.model, data, qi)
        r = ik.rcm.from_pose(data.oMf[ik.frame])
        yield qi, r + step * rng.normal(0, 1, 4) * np.array([3e-3, 3e-3, 1e-3, 3e-3])


@pytest.mark.parametrize("range_gain", [0.0, 0.05])
def test_hot_path_equals_reference(scene, foot, range_gain):
    ik = RcmIK(foot, config=scene.ik, rcm_limits=scene.rcm_limits, range_gain=range_gain)
    n = 0
    for q, r in _cases(ik, 300, 1):
        res = ik.step(q, r)
        if res.limited:
            continue
        n += 1
        assert np.allclose(res.dq, reference_step(ik, q, r), rtol=1e-9, atol=1e-12)
    assert n > 150                     # most random steps near home hit no limit


def test_range_cost_pushes_away_from_the_nearer_limit(scene, foot):
    ik = RcmIK(foot, config=scene.ik, range_gain=0.05)
    q = ik.q_home.copy()
    q[5] = ik.q_hi[5] - 0.2            # joint 6 near its upper bound
    data = ik.params
    z_with = reference_step(ik, q, ik.home_rcm())
    ik0 = RcmIK(foot, config=scene.ik, range_gain=0.0)
    z_without = reference_step(ik0, q, ik0.home_rcm())
    assert z_with[5] < z_without[5]    # the self-motion moves joint 6 further down with it
    assert data["range_gain"] == 0.05


def test_explain_reports_the_mechanisms_and_leaves_the_step_unchanged(scene, foot):
    ik = RcmIK(foot, config=scene.ik, rcm_limits=scene.rcm_limits)
    ref = RcmIK(foot, config=scene.ik, rcm_limits=scene.rcm_limits)
    rng = np.random.default_rng(3)
    seen = set()
    for q, r in _cases(ik, 200, 2, step=10.0):
        q = np.clip(q + rng.normal(0, 0.5, ik.nq) * (rng.random() < 0.3), ik.q_min, ik.q_max)
        res, why = ik.explain(q, r)
        assert np.array_equal(res.dq, ref.step(q, r).dq)         # the same step
        assert why["fixed"].shape == (ik.nq,) and 0.0 <= why["roll_available"] <= 1.0 + 1e-9
        if why["fixed"].any():
            seen.add("position")
            assert res.limited
        if why["task_velocity_scale"] < 1.0:
            seen.add("velocity")
            assert np.abs(res.dq).max() <= ik.v_step.max() + 1e-12
        if why["scale"] < 1.0:
            seen.add("singularity")
    assert ik._why is None
    assert {"position", "velocity"} <= seen

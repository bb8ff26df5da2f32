"""Ruckig smoother: limits, per-DOF position/velocity switching without jumps, errors, batch = loop."""

import numpy as np
import pytest

from footteleop.errors import ConfigError
from footteleop.robot import load_scene
from footteleop.trajectory import Smoother, smoother_from_config

DT = 1e-3
V = np.array([0.5, 0.5, 0.05, 1.5])
A = np.array([2.0, 2.0, 0.25, 6.0])
J = np.array([20.0, 20.0, 2.5, 60.0])
TOL = 1e-9


def _random_commands(n, rng):
    """Piecewise targets with random per-DOF mode switches (synthetic)."""
    tp, tv, vm = np.empty((n, 4)), np.empty((n, 4)), np.empty((n, 4), bool)
    i = 0
    while i < n:
        k = int(rng.integers(20, 400))
        tp[i:i + k] = rng.uniform(-1, 1, 4) * np.array([1.0, 1.0, 0.1, 3.0])
        tv[i:i + k] = rng.uniform(-2, 2, 4) * V          # may exceed v_max: must be limited
        vm[i:i + k] = rng.random(4) < 0.5
        i += k
    return tp, tv, vm


def _check_limits(out):
    p, v, a = out.position, out.velocity, out.acceleration
    assert np.all(np.abs(v) <= V + TOL)
    assert np.all(np.abs(a) <= A + TOL)
    jerk = np.diff(a, axis=0) / DT
    assert np.all(np.abs(jerk) <= J * (1 + 1e-6) + 1e-6)
    # continuity: no jump in position or velocity between cycles, in any mode
    assert np.all(np.abs(np.diff(p, axis=0)) <= V * DT * (1 + 1e-6) + TOL)
    assert np.all(np.abs(np.diff(v, axis=0)) <= A * DT * (1 + 1e-6) + TOL)


def test_limits_hold_under_random_switching():
    rng = np.random.default_rng(0)
    tp, tv, vm = _random_commands(10_000, rng)
    s = Smoother(4, DT, V, A, J)
    out = s.run(tp, tv, vm)
    assert out.ok.all() and s.errors == 0
    _check_limits(out)
    assert np.any(np.abs(out.velocity) > 0.9 * V)        # the limits were actually reached


def test_position_target_is_reached_and_velocity_mode_tracks_rate():
    s = Smoother(4, DT, V, A, J)
    out = s.run(np.tile([0.3, -0.2, 0.05, 1.0], (4000, 1)))
    assert np.allclose(out.position[-1], [0.3, -0.2, 0.05, 1.0], atol=1e-9)
    s.reset(np.zeros(4))
    tv = np.array([0.2, -0.3, 0.02, 5.0])                 # last one above v_max
    out = s.run(np.zeros((2000, 4)), np.tile(tv, (2000, 1)), np.ones(4, bool))
    assert np.allclose(out.velocity[-1], np.minimum(np.abs(tv), V) * np.sign(tv))


def test_switch_keeps_state():
    s = Smoother(4, DT, V, A, J)
    tv = np.array([0.4, 0.0, 0.0, 0.0])
    s.run(np.zeros((500, 4)), np.tile(tv, (500, 1)), [True, False, False, False])
    p, v, a = s.state
    assert v[0] == pytest.approx(0.4)
    # DOF 0 switches to position control toward where it is: it must brake, not stop dead
    p1, v1, a1 = s.step(p, np.zeros(4), [False, False, False, False])
    assert abs(v1[0] - v[0]) <= A[0] * DT + TOL and abs(p1[0] - p[0]) <= V[0] * DT + TOL
    out = s.run(np.tile(p, (3000, 1)))
    _check_limits(out)
    assert np.allclose(out.position[-1], p, atol=1e-9)    # overshot, then came back


def test_errors_hold_and_count():
    s = Smoother(4, DT, V, A, J)
    s.run(np.tile([0.1, 0, 0, 0], (50, 1)))
    before = s.state
    p, v, a = s.step([np.nan, 0, 0, 0])
    assert s.errors == 1 and np.array_equal(p, before[0]) and np.array_equal(v, before[1])
    out = s.run(np.tile([0.1, 0, 0, 0], (3000, 1)))       # recovers from the held state
    assert out.ok.all() and np.allclose(out.position[-1], [0.1, 0, 0, 0])
    with pytest.raises(ConfigError):
        Smoother(4, DT, [1, 1, -1, 1], A, J)


def test_batch_equals_loop():
    rng = np.random.default_rng(3)
    tp, tv, vm = _random_commands(2000, rng)
    tp[700] = np.nan                                       # an error in the middle
    a = Smoother(4, DT, V, A, J, position=[0.1, 0, 0, 0]).run(tp, tv, vm)
    s = Smoother(4, DT, V, A, J, position=[0.1, 0, 0, 0])
    for i in range(len(tp)):
        p, v, acc = s.step(tp[i], tv[i], vm[i])
        assert np.array_equal(p, a.position[i]) and np.array_equal(v, a.velocity[i])
        assert np.array_equal(acc, a.acceleration[i])
    assert not a.ok[700] and a.ok.sum() == len(tp) - 1


def test_from_scene_config():
    traj = load_scene().trajectory
    s = smoother_from_config(traj)
    assert s.dt == traj["dt"] and s.v_max[0] == pytest.approx(np.radians(30.0)) and s.v_max[2] == 0.05


def test_reset_plans_afresh_from_the_state_set():
    """Ruckig re-plans only when its input differs from what its last plan predicts; a reset to
    exactly that state must still plan afresh, so a reset smoother equals a new one set to the
    same state, bit for bit (the holds reset the pipeline's smoother and its shadow together,
    teleop/holds.py; a continued old plan differs in the last bits: 3.6e-15 here)."""
    lim = ([0.5236, 0.5236, 0.05, 1.5708], [2.0944, 2.0944, 0.25, 6.2832],
           [20.944, 20.944, 2.5, 62.832])
    target = [0.24, -0.1, 0.12, 0.7]
    s1 = Smoother(4, 1e-3, *lim)
    for _ in range(57):                      # mid-plan: accelerating on every DOF
        s1.step(target)
    state = s1.state
    assert np.abs(state[1]).min() > 0
    s1.reset(*state)
    s2 = Smoother(4, 1e-3, *lim)
    s2.reset(*state)
    for _ in range(400):
        for a, b in zip(s1.step(target), s2.step(target)):
            np.testing.assert_array_equal(a, b)

"""Holds stop where the arm is (issue 14): the brake's profile, the stop distance and time of the
tip from the fastest allowed speed for every kind of hold, and zero joint motion once stopped.

The arm is driven with synthetic foot forces (the device model's readings for scripted foot
intents, FootInterface.forces_from_intent) to the smoother's velocity limit; then a hold starts.
"""

import math

import numpy as np
import pytest

from footteleop.device import FootInterface
from footteleop.mapping import fit_mapping
from footteleop.robot import load_scene
from footteleop.teleop import Pipeline
from footteleop.trajectory import Smoother
from footteleop.trajectory.brake import DEFAULT_A_STOP, DEFAULT_J_STOP, Brake, stop_distance, stop_time

from test_pipeline import subject9

DT = 1e-3
STOP_MM, STOP_S = 2.0, 0.100          # the goals


@pytest.fixture(scope="module")
def parts():
    dev = FootInterface.default()
    return dev, load_scene(), fit_mapping("kinematic", subject9(), dev)


def test_brake_profile_matches_its_formula_and_ends_exactly_at_rest():
    v = np.array([math.radians(30), math.radians(30), 0.05, math.radians(90)])
    s = Smoother(4, DT, v, np.ones(4), np.ones(4))
    s.reset(np.zeros(4), v, np.zeros(4))
    b = Brake()
    n = 1
    while not b.step(s):
        n += 1
        assert n < 1000
    p, vel, acc = s.state
    assert not vel.any() and not acc.any()
    np.testing.assert_allclose(p, stop_distance(v, DEFAULT_A_STOP, DEFAULT_J_STOP), rtol=1e-6)
    assert abs(n * DT - stop_time(v, DEFAULT_A_STOP, DEFAULT_J_STOP).max()) <= 1.5 * DT
    assert b.step(s)                                   # at rest: stays there
    np.testing.assert_array_equal(s.state[0], p)


def _drive_to_speed(p, dev, n=370):
    """Foot steps to 0.9 of x, y (pan, insertion) and theta (tilt) in 50 ms: the smoother
    runs at its velocity limit on all three. Returns the last forces."""
    w = dev.workspace
    F = dev.forces_from_intent_batch(np.tile([0.9 * w[0], 0.9 * w[1], 0.0, 0.9 * w[3]], (n, 1))
                                     * np.minimum(np.arange(n) * DT / 0.05, 1.0)[:, None])
    p.engage()
    for k in range(n):
        o = p.step(F[k], k * DT)
        if o.reason == "disengaged":
            p.engage()
    return F[-1], n * DT


def _tip(p, q):
    return p.arm.tool_pose(q).translation.copy()


@pytest.mark.parametrize("kind", ["deadman", "fault", "input_loss", "disengaged"])
def test_every_hold_stops_the_tip_within_2mm_and_100ms_then_freezes(parts, kind):
    dev, scene, model = parts
    p = Pipeline(model, device=dev, scene=scene, sample_hz=1000.0)
    if kind == "deadman":
        # the foot rests at 0.9 of its range, the operator re-engages there (the arm at rest);
        # then the foot leaves the pedal: u -> 0 drives the arm back at full speed until the
        # deadman trips after deadman_hold (300 ms of quiet)
        f_last, t = _drive_to_speed(p, dev, 1500)
        p.disengage()
        p.step(f_last, t)
        assert p.engage()
        p.step(f_last, t + DT)
        t += 2 * DT
    else:
        f_last, t = _drive_to_speed(p, dev)
        v = np.abs(p.trajectory.velocity) / p.v_max
        assert v[0] > 0.99 and v[1] > 0.95 and v[2] > 0.99  # pan, tilt, insertion at v_max
    home = np.asarray(dev.home_forces, float)
    nan = np.full(8, np.nan)
    Q, why = [p.ik.q.copy()], [""]            # Q[0]: before the first step below
    k_hold = None
    for k in range(1500):
        if kind == "deadman":
            f = home                          # foot off: trips after deadman_hold (300 ms)
        elif kind == "fault":
            f = nan                           # every sample refused (then input_loss at 100 ms)
        elif kind == "input_loss":
            f = None                          # the stream stops (input_loss at 100 ms)
        else:
            f = f_last
            if k == 0:
                p.disengage()                 # the operator's hold
        o = p.step(f, t + k * DT)
        if k_hold is None and o.hold and (o.reason == kind or kind == "fault"):
            k_hold = k + 1                    # index in Q of the first held cycle
            q_before = Q[-1]
            v = np.abs(p.trajectory.velocity) / p.v_max
            assert v[0] > 0.85 and v[2] > 0.85, f"{kind}: not at speed at the hold ({v})"
        Q.append(o.q.copy())
        why.append(o.reason)
    Q = np.array(Q)
    assert k_hold is not None
    moving = np.nonzero(np.abs(np.diff(Q[k_hold - 1:], axis=0)).max(axis=1) > 0)[0]
    k_rest = k_hold + (moving[-1] + 1 if len(moving) else 0)
    d_mm = np.linalg.norm(_tip(p, Q[-1]) - _tip(p, q_before)) * 1e3
    t_ms = (k_rest - k_hold + 1) * DT * 1e3
    print(f"\n{kind}: tip stopped in {t_ms:.0f} ms over {d_mm:.3f} mm; "
          f"max |dq| after rest = {np.abs(np.diff(Q[k_rest:], axis=0)).max():.1e} rad")
    assert d_mm <= STOP_MM and t_ms <= STOP_S * 1e3
    # 0 nullspace drift while held: the joints do not move at all once at rest (> 1 s here)
    assert len(Q) - k_rest > 1000
    assert np.abs(Q[k_rest:] - Q[k_rest]).max() == 0.0
    assert p.report()["monitor_trips"] == {"non_finite": 0, "position": 0, "velocity": 0}


def test_engage_after_a_hold_starts_from_where_the_arm_stopped(parts):
    dev, scene, model = parts
    p = Pipeline(model, device=dev, scene=scene, sample_hz=1000.0)
    f_last, t = _drive_to_speed(p, dev)
    p.disengage()
    for k in range(200):
        o = p.step(f_last, t + k * DT)
    q_stop = o.q.copy()
    assert p.engage()
    for k in range(200, 400):                 # same foot pose: nothing to do
        o = p.step(f_last, t + k * DT)
    d = np.linalg.norm(_tip(p, o.q) - _tip(p, q_stop))
    assert d < 1e-4                           # re-latched at the stop, not the old target

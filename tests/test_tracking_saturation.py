"""Where the arm cannot follow: saturation keeps the operator's mapping (teleop/saturation.py).

A scripted roll move (foot phi from home to 90 % of its half-range, held, back home) on an arm
that cannot roll beyond +-15 deg (the IK clamps its roll target there, as it would at a joint it
cannot move further), so the roll the command asks for (~40 deg) is out of reach. Forces are synthetic: the device model's readings for the scripted
foot intent (FootInterface.forces_from_intent), mapped by the kinematic model of subject 9.

The assertions are against the operator's command, not against the saturated reference: the
saturation has to act, the mapping (r0, u0, rho) must not move, and when the foot is back home
the instrument must be back where the mapping puts it (home). The back-calculation it replaced
(teleop/windup.py) shifts the mapping: the same checks fail for it (last test).
"""

import math

import numpy as np
import pytest

from footteleop.device import FootInterface
from footteleop.mapping import fit_mapping
from footteleop.paths import resolve_recording
from footteleop.recording import read_recording
from footteleop.robot import load_scene
from footteleop.teleop import Pipeline
from footteleop.teleop.saturation import Saturation

DT = 1e-3
ROLL_REACH = math.radians(15.0)


@pytest.fixture(scope="module")
def parts():
    dev = FootInterface.default()
    rec = read_recording(resolve_recording("subject09.csv"))
    return dev, load_scene(), fit_mapping("kinematic", rec, dev)


def restricted(parts, saturation=True, windup=False):
    """A pipeline whose arm cannot roll beyond +-15 deg: the IK clamps the roll of its target
    there (the command law's own limit stays at its configured +-100 deg)."""
    dev, scene, model = parts
    p = Pipeline(model, device=dev, scene=scene, sample_hz=1000.0)
    ik = p.ik.ik
    lim = ik.rcm_limits.copy()
    lim[3] = (-ROLL_REACH, ROLL_REACH)
    ik.set_rcm_limits(lim)
    p.saturation.enabled = saturation
    p.windup.enabled = windup
    return p


def roll_forces(dev, peak=0.9, t_move=0.6, t_hold=1.0, t_back=0.6, t_rest=2.0):
    """Forces (n, 8): phi (the roll source) min-jerk to ``peak`` x its half-range, held, back."""
    t = np.arange(0.0, t_move + t_hold + t_back + t_rest, DT)
    s = lambda x: 10 * x**3 - 15 * x**4 + 6 * x**5                      # noqa: E731
    up = s(np.clip(t / t_move, 0, 1))
    down = s(np.clip((t - t_move - t_hold) / t_back, 0, 1))
    P = np.zeros((len(t), 4))
    P[:, 2] = peak * dev.workspace[2] * (up - down)
    return dev.forces_from_intent_batch(P)


def drive(p, F):
    out = {"q": [], "r_target": [], "sat": [], "reason": [], "e": [], "roll": []}
    for k, f in enumerate(F):
        o = p.step(f, k * DT)
        if o.reason == "disengaged":
            p.engage()
        out["q"].append(o.q.copy())
        out["r_target"].append(o.r_target.copy())
        out["sat"].append(o.saturated.copy())
        out["reason"].append(o.reason)
        out["e"].append(o.command_error)
        out["roll"].append(o.command_roll_error)
    return {k: np.array(v) for k, v in out.items()}


def test_saturates_keeps_the_mapping_and_returns(parts):
    dev = parts[0]
    p = restricted(parts)
    F = roll_forces(dev)
    run = drive(p, F)
    r_home = p.r_home
    rt = run["r_target"]
    assert math.degrees(rt[:, 3].max()) > 30.0          # the command asks for the roll ...
    assert run["sat"][:, 3].sum() > 100                  # ... the arm cannot give it: saturated
    rep = p.report()
    assert rep["mapping_shifts"] == 0
    assert rep["saturated_fraction"] > 0.0
    assert rep["mechanisms"]["saturated_by_coordinate"]["roll"] > 100
    # the foot is home again: the command is home (mapping kept) and so is the instrument. A
    # foot at home reads as "foot off" (deadman): that hold brakes from the last residual speed
    # and holds the command where the arm stopped (teleop/holds.py), within 0.1 deg of home
    assert np.abs(rt[-1] - r_home).max() < 2e-3
    assert run["e"][-1] < 1e-3 and math.degrees(run["roll"][-1]) < 2.0
    tip_home = p.arm.tool_pose(p.arm.q_home).translation
    assert np.linalg.norm(p.arm.tool_pose(run["q"][-1]).translation - tip_home) < 1e-3
    assert not run["sat"][-500:].any()
    assert rep["joint_limit_violations"] == 0 and rep["velocity_limit_violations"] == 0
    assert rep["rcm_error_mm"]["max"] < 0.5


def test_reachable_move_is_tracked_against_the_command(parts):
    """Without the restriction the same move is reachable: no saturation, and the tool follows
    the unclamped Ruckig trajectory of the command within 1 mm and 2 deg every cycle."""
    dev, scene, model = parts
    p = Pipeline(model, device=dev, scene=scene, sample_hz=1000.0)
    run = drive(p, roll_forces(dev))
    rep = p.report()
    assert not run["sat"].any() and rep["saturated_fraction"] == 0.0
    assert rep["command_tracking_error_smoothed_mm"]["max"] < 1.0
    assert rep["roll_error_deg"]["max"] < 2.0
    assert rep["mapping_shifts"] == 0


def test_backcalculation_shifts_the_mapping(parts):
    """The old anti-windup (teleop/windup.py) pulls rho back to the arm: the detector counts
    it, and after the foot is home the command is not home: the mapping moved without a clutch.
    (Here the arm's wrist, joints 5-7, is held within +-15 deg of home in the IK, so the IK
    itself lags, which is what the back-calculation reacts to.)"""
    dev = parts[0]
    p = Pipeline(parts[2], device=dev, scene=parts[1], sample_hz=1000.0)
    p.saturation.enabled, p.windup.enabled = False, True
    ik = p.ik.ik
    for j in (4, 5, 6):
        ik.q_lo[j], ik.q_hi[j] = ik.q_home[j] - ROLL_REACH, ik.q_home[j] + ROLL_REACH
    ik._Cq = np.stack([ik.q_hi, ik.q_lo, ik.q_home])
    run = drive(p, roll_forces(dev))
    rep = p.report()
    assert p.windup.clamps > 0
    assert rep["mapping_shifts"] > 0
    assert math.degrees(abs(run["r_target"][-1, 3] - p.r_home[3])) > 5.0


def test_mapping_shift_between_cycles_is_counted(parts):
    """Anything that moves the law's offset outside Command.step counts, also between cycles."""
    dev, scene, model = parts
    p = Pipeline(model, device=dev, scene=scene, sample_hz=1000.0)
    F = roll_forces(dev)
    for k in range(300):
        if p.step(F[k], k * DT).reason == "disengaged":
            p.engage()
    assert p.report()["mapping_shifts"] == 0
    p.command.law.rho[3] += 0.01
    p.step(F[300], 300 * DT)
    assert p.report()["mapping_shifts"] == 1


def _foot_ik(parts):
    """(foot arm, its RcmIK, a factory of fresh smoothers with the scene's limits)."""
    from footteleop.ik import RcmIK
    from footteleop.trajectory import Smoother

    _, scene, _ = parts
    arm = scene.arm("foot")
    tr = scene.trajectory
    return (arm, RcmIK(arm, config=scene.ik, rcm_limits=scene.rcm_limits),
            lambda: Smoother(4, 1e-3, tr["v_max"], tr["a_max"], tr["j_max"]))


def _clamp_case(parts, dq_given):
    """The arm moves one IK step toward a tilt 2 deg away (its tilt rate v_a > 0); the smoother's
    tilt is 0.05 rad ahead of the arm and moving at 3 v_a. Returns (v_a, velocity after the clamp)."""
    arm, ik, smoother = _foot_ik(parts)
    sm = smoother()
    sat = Saturation(ik, sm)
    q0 = arm.q_home.copy()
    r_home = sat.achieved(q0)
    res = ik.step(q0, r_home + np.array([0.0, math.radians(2.0), 0.0, 0.0]))
    q1 = res.q.copy()
    va = sat.arm_rate(q1, res.dq, sat.achieved(q1))
    assert va[1] > 0.05                                  # the arm is moving in tilt (rad/s)
    p = sat.achieved(q1) + np.array([0.0, 0.05, 0.0, 0.0])
    sm.reset(p, np.array([0.0, 3.0 * va[1], 0.0, 0.0]), np.array([0.0, 1.0, 0.0, 0.0]))
    assert sat.step(q1, p, dq=res.dq if dq_given else None)
    assert sat.saturated[1]
    return va, sm.state


def test_clamp_keeps_the_arms_speed(parts):
    """A clamped coordinate keeps the arm's own rate (not 0): the reference moves on as fast as
    the arm does, so a short slow-down is not followed by a restart from rest (subject 08 at
    359.6 s: a one-cycle tilt clamp to rest left the reference 3.3 deg behind the command's
    smoothed trajectory for 0.7 s, 11.4 mm; docs/teleop-ik.md)."""
    va, (p, v, a) = _clamp_case(parts, True)
    assert v[1] == pytest.approx(va[1], rel=1e-9)
    assert a[1] == pytest.approx(1.0 * va[1] / (3.0 * va[1]))   # scaled as v was (1/3)
    # without the arm's step (v_a = 0): the velocity pointing away from the band is cut to 0
    _, (_, v0, a0) = _clamp_case(parts, False)
    assert v0[1] == 0.0 and a0[1] == 0.0


def test_clamp_never_speeds_up_or_reverses(parts):
    """The arm's rate bounds the kept velocity from above only: a reference slower than the arm
    keeps its own velocity (and acceleration), one moving away with the arm going back stops
    (both 0)."""
    arm, ik, smoother = _foot_ik(parts)
    q0 = arm.q_home.copy()
    for sign, want in ((+1.0, "own"), (-1.0, "zero")):
        sm = smoother()
        sat = Saturation(ik, sm)
        r0 = sat.achieved(q0)
        res = ik.step(q0, r0 + np.array([0.0, sign * math.radians(2.0), 0.0, 0.0]))
        q1 = res.q.copy()
        va = sat.arm_rate(q1, res.dq, sat.achieved(q1))[1]
        v_ref = 0.3 * abs(va)                   # reference ahead (over the band), moving + slowly
        sm.reset(sat.achieved(q1) + np.array([0.0, 0.05, 0.0, 0.0]),
                 np.array([0.0, v_ref, 0.0, 0.0]), np.array([0.0, 2.0, 0.0, 0.0]))
        assert sat.step(q1, sm.state[0], dq=res.dq) and sat.saturated[1]
        _, v, a = sm.state
        # kept: its own velocity and acceleration; stopped: both 0
        assert (v[1], a[1]) == ((v_ref, 2.0) if want == "own" else (0.0, 0.0)), (sign, va, v, a)


def test_clamp_at_a_position_limit_stops_the_reference(parts):
    """Where a joint is at its position limit the arm's path has run out: the clamped coordinate
    stops (v = a = 0) even though the arm still moves along it (the self-motion of the other
    joints), so the reference does not drive the arm further along a branch that ends there."""
    arm, ik, smoother = _foot_ik(parts)
    sm = smoother()
    sat = Saturation(ik, sm)
    q0 = arm.q_home.copy()
    res = ik.step(q0, sat.achieved(q0) + np.array([0.0, math.radians(2.0), 0.0, 0.0]))
    q1, dq = res.q.copy(), res.dq.copy()
    va = sat.arm_rate(q1, dq, sat.achieved(q1))[1]
    assert va > 0.05 and not sat.at_position_limit(q1)
    # the same step with joint 1 moved onto its soft upper bound (the arm's tilt rate is similar)
    off = ik.q_hi[0] - q1[0]
    q1[0] += off
    assert sat.at_position_limit(q1)
    assert sat.arm_rate(q1, dq, sat.achieved(q1))[1] > 0.0    # without the gate: v would be > 0
    sm.reset(sat.achieved(q1) + np.array([0.0, 0.05, 0.0, 0.0]),
             np.array([0.0, 3.0 * abs(va), 0.0, 0.0]), np.array([0.0, 1.0, 0.0, 0.0]))
    assert sat.step(q1, sm.state[0], dq=dq) and sat.saturated[1]
    _, v, a = sm.state
    assert v[1] == 0.0 and a[1] == 0.0


def test_float_tracking_and_saturation_equal_the_array_reference(parts):
    """CommandTracking.step (ToolPose floats, the shadow on lists) and Saturation.lag on those
    floats against step_reference (arrays, TrajectoryStage.step): the saturating roll course
    gives the same cycles bit for bit, saturation clamps included."""
    dev = parts[0]
    F = roll_forces(dev)
    fast, ref = restricted(parts), restricted(parts)
    ref.tracking.step = ref.tracking.step_reference      # instance attribute: the old form
    keys = ("q", "r", "r_smoothed", "saturated")
    floats = ("command_error", "command_roll_error", "smoothed_error", "smoothed_roll_error")
    sat = 0
    for k, f in enumerate(F):
        a, b = fast.step(f, k * DT), ref.step(f, k * DT)
        for p_, o in ((fast, a), (ref, b)):
            if o.reason == "disengaged":
                p_.engage()
        for key in keys:
            assert np.array_equal(getattr(a, key), getattr(b, key), equal_nan=True), (k, key)
        assert [getattr(a, x) for x in floats] == [getattr(b, x) for x in floats], k
        sat += bool(a.saturated.any())
    assert sat > 100                      # the clamp path ran (ToolPose.arrays in achieved)
    assert isinstance(ref.tracking.fk, tuple) and not isinstance(fast.tracking.fk, tuple)

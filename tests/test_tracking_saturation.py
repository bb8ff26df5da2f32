"""Where the arm cannot follow: saturation keeps the operator's mapping (teleop/saturation.py).

A scripted roll move (foot phi from home to 90 % of its half-range, held, back home) on an arm
whose joint 7 is restricted to +-15 deg about home in the IK, so the roll the command asks for
(~40 deg) is out of reach. Forces are synthetic: the device model's readings for the scripted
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

DT = 1e-3
J7 = math.radians(15.0)


@pytest.fixture(scope="module")
def parts():
    dev = FootInterface.default()
    rec = read_recording(resolve_recording("subject09.csv"))
    return dev, load_scene(), fit_mapping("kinematic", rec, dev)


def restricted(parts, saturation=True, windup=False):
    """A pipeline whose IK keeps joint 7 within +-15 deg of home (the pipeline's own limit
    check still uses the URDF box)."""
    dev, scene, model = parts
    p = Pipeline(model, device=dev, scene=scene, sample_hz=1000.0)
    ik = p.ik.ik
    ik.q_lo[6], ik.q_hi[6] = ik.q_home[6] - J7, ik.q_home[6] + J7
    ik._Cq = np.stack([ik.q_hi, ik.q_lo, ik.q_home])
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
    # the foot is home again: the command is home (mapping kept) and so is the instrument
    assert np.abs(rt[-1] - r_home).max() < 1e-6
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
    """The old anti-windup pulled rho back: the detector counts it, and after the foot is home
    the command (and the instrument) are not home: the mapping moved without a clutch."""
    dev = parts[0]
    p = restricted(parts, saturation=False, windup=True)
    run = drive(p, roll_forces(dev))
    rep = p.report()
    assert rep["mapping_shifts"] > 0
    assert math.degrees(abs(run["r_target"][-1, 3] - p.r_home[3])) > 5.0

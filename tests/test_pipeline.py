"""Pipeline: no jumps (clutch, elastic/isometric boundary), deadman and input-loss hold, bad
samples rejected before the arm, Ruckig limits, batch (run) = loop. Foot forces are synthetic:
the device model's readings for scripted foot intents (FootInterface.forces_from_intent)."""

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


def subject9():
    """The shipped subject 9 (synthetic cohort), else the same subject simulated (same seed)."""
    try:
        return read_recording(resolve_recording("subject09.csv"))
    except Exception:
        from footteleop.subjects.cohort import cohort_params
        from footteleop.subjects.model import simulate

        return simulate(cohort_params()[8])


@pytest.fixture(scope="module")
def parts():
    dev = FootInterface.default()
    rec = subject9()
    return dev, load_scene(), fit_mapping("kinematic", rec, dev)


def make(parts, sample_hz=1000.0):
    dev, scene, model = parts
    return Pipeline(model, device=dev, scene=scene, sample_hz=sample_hz)


def mj(s):
    s = np.clip(s, 0.0, 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def intents(dev, n, dof, peak, t_move=0.5):
    """(n, 4) foot intent: DOF ``dof`` from home to ``peak`` x its half-range (min-jerk over
    t_move s), then held; > 1 pushes beyond the boundary (isometric)."""
    P = np.zeros((n, 4))
    t = np.arange(n) * DT
    P[:, dof] = peak * dev.workspace[dof] * mj(t / t_move)
    return P


def tip_spread(p, Q):
    """Largest distance (m) of the tool tip over the configurations Q from the first one."""
    T = np.array([p.arm.tool_pose(q).translation for q in Q])
    return float(np.linalg.norm(T - T[0], axis=1).max())


def drive(p, F, t0=0.0, engage=True):
    """Step the pipeline over forces F (n, 8), one sample per cycle; returns q, dq, r_target, r."""
    n = len(F)
    Q, dQ, RT, R, why = np.zeros((n, 7)), np.zeros((n, 7)), np.zeros((n, 4)), np.zeros((n, 4)), []
    for k in range(n):
        o = p.step(F[k] if F[k] is not None else None, t0 + k * DT)
        if engage and o.reason == "disengaged":
            p.engage()
        Q[k], dQ[k], RT[k], R[k] = o.q, o.dq, o.r_target, o.r
        why.append(o.reason)
    return Q, dQ, RT, R, why


def test_boundary_crossing_no_jump_in_command_or_joint_velocity(parts):
    dev = parts[0]
    p = make(parts)
    n = 3000
    P = intents(dev, n, 0, 1.6, t_move=1.5)          # right, through the stop at t ~ 0.9 s
    F = dev.forces_from_intent_batch(P)
    iso = dev.modes_batch(F).isometric[:, 0]
    k_b = int(np.argmax(iso))
    assert 200 < k_b < n - 500, "the push must cross the boundary inside the run"
    Q, dQ, RT, R, why = drive(p, F)
    assert why[k_b] == ""
    V = np.diff(RT[:, 0]) / DT                         # command velocity of pan
    win = slice(k_b - 50, k_b + 50)
    dv = np.abs(np.diff(V))[win].max()
    assert dv < 0.05 * np.abs(V[100:]).max(), dv       # no step at the stop
    assert RT[-1, 0] - RT[k_b, 0] > 0.01               # the rate part moved pan beyond the stop
    # joint velocity: bounded step between cycles around the boundary (Ruckig + IK)
    ddq = np.abs(np.diff(dQ / DT, axis=0))[win].max()
    assert ddq < 0.05 * np.abs(dQ / DT).max() + 1e-3, ddq


def test_clutch_reengage_no_jump(parts):
    dev = parts[0]
    p = make(parts)
    n = 1500
    F1 = dev.forces_from_intent_batch(intents(dev, n, 1, 0.8))     # forward: insertion
    Q, dQ, RT, R, _ = drive(p, F1)
    p.disengage()
    # foot goes back home and out to the left while the clutch is open
    P2 = np.zeros((n, 4))
    P2[:, 1] = 0.8 * dev.workspace[1] * (1 - mj(np.arange(n) * DT / 0.5))
    P2[:, 0] = -0.7 * dev.workspace[0] * mj(np.arange(n) * DT / 0.5)
    Q2, dQ2, RT2, R2, why2 = drive(p, dev.forces_from_intent_batch(P2), t0=n * DT, engage=False)
    assert set(why2[1:]) == {"disengaged"}
    assert np.allclose(RT2, RT2[0])                                 # command held
    held_q = Q2[-1].copy()
    assert p.engage()
    # re-engage with the foot off-centre: the first cycles stay where the arm is
    P3 = np.tile(P2[-1], (500, 1))
    Q3, dQ3, RT3, R3, why3 = drive(p, dev.forces_from_intent_batch(P3), t0=2 * n * DT)
    assert why3[0] == ""
    assert np.allclose(RT3, RT2[-1], atol=1e-12)
    assert np.abs(Q3 - held_q).max() < 1e-4
    # then it follows the foot again, smoothly
    P4 = P3[-1] + np.outer(mj(np.arange(n) * DT / 0.5), [0.5 * dev.workspace[0], 0, 0, 0])
    Q4, dQ4, RT4, R4, _ = drive(p, dev.forces_from_intent_batch(P4), t0=2 * n * DT + 0.5)
    assert RT4[-1, 0] - RT3[-1, 0] > 0.05
    step = np.abs(np.diff(np.vstack([dQ3[-1:], dQ4]) / DT, axis=0)).max()
    assert step < 0.05 * np.abs(dQ4 / DT).max() + 1e-3


def test_deadman_and_input_loss_hold(parts):
    dev = parts[0]
    p = make(parts)
    n = 800
    F = dev.forces_from_intent_batch(intents(dev, n, 0, 0.9))
    drive(p, F)
    # foot off: forces exactly at pretension -> hold after hold_ms, arm stops
    off = np.tile(dev.home_forces, (1500, 1))
    Q, dQ, RT, R, why = drive(p, off, t0=n * DT)
    k = why.index("deadman")
    assert abs(k * DT - p.command.config.deadman_hold) < 0.01
    # the hold brakes (trajectory/brake.py, <= 40 ms) and then the command and the joints stay
    # exactly where the arm stopped: no nullspace drift (issue 14)
    kb = k + 60
    assert np.array_equal(RT[kb:], np.broadcast_to(RT[kb], RT[kb:].shape))
    assert np.abs(Q[kb:] - Q[kb]).max() == 0.0
    assert tip_spread(p, Q[-200:]) < 1e-6
    # foot back on (slightly to the right), then samples stop arriving
    F2 = dev.forces_from_intent_batch(np.tile([0.3 * dev.workspace[0], 0, 0, 0], (300, 1)))
    Q2, dQ2, RT2, R2, why2 = drive(p, F2, t0=(n + 1500) * DT)
    assert why2[-1] == ""
    Q3, dQ3, RT3, R3, why3 = drive(p, [None] * 1500, t0=(n + 1800) * DT)
    timeout = p.command.config.input_timeout
    assert why3[int(timeout / DT) + 2] == "input_loss"
    assert tip_spread(p, Q3[-200:]) < 1e-6
    # the stream resumes: still held until an explicit engage
    Q4, dQ4, RT4, R4, why4 = drive(p, F2, t0=(n + 3300) * DT, engage=False)
    assert set(why4) == {"input_loss"} and np.allclose(RT4, RT3[-1])
    assert tip_spread(p, np.vstack([Q3[-1:], Q4])) < 1e-6
    assert p.engage()
    Q5, dQ5, RT5, R5, why5 = drive(p, F2[:100], t0=(n + 3600) * DT)
    assert why5[0] == "" and np.allclose(RT5[0], RT4[-1])


def test_bad_samples_never_reach_the_arm(parts):
    dev = parts[0]
    p = make(parts)
    n = 600
    F = list(dev.forces_from_intent_batch(intents(dev, n, 0, 0.9)))
    bad = {100: np.full(8, np.nan), 101: np.r_[F[101][:7], np.inf], 200: F[200] * 1000,
           300: F[300][:5], 301: np.r_[F[301][:7], -50.0], 400: "not a sample"}
    for k, v in bad.items():
        F[k] = v
    Q, dQ, RT, R, why = drive(p, F)
    assert np.all(np.isfinite(Q)) and np.all(np.isfinite(RT))
    for k in bad:
        assert why[k] == "fault"
        assert np.array_equal(RT[k], RT[k - 1])                   # the command holds
    rep = p.report()
    assert rep["faults"] == {"nan": 2, "range": 2, "shape": 2}
    assert rep["samples"] == n
    assert rep["joint_limit_violations"] == 0


def test_ruckig_limits_and_run_equals_loop(parts):
    dev = parts[0]
    n = 2500
    # an adversarial foot: full-speed reversals beyond the boundary on every DOF
    t = np.arange(n) * DT
    P = 1.4 * np.sign(np.sin(2 * np.pi * 1.5 * t))[:, None] * dev.workspace[None, :]
    P[:, 1] *= np.cos(2 * np.pi * 0.7 * t)
    F = dev.forces_from_intent_batch(P)
    a = make(parts)
    res = a.run(F)                                   # one sample per cycle
    b = make(parts)
    Q, dQ, RT, R, why = drive(b, F)
    assert np.array_equal(res.q, Q) and np.array_equal(res.r_target, RT)
    assert list(res.reason) == why
    v = np.diff(res.r, axis=0) / DT
    acc = np.diff(v, axis=0) / DT
    assert np.all(np.abs(v) <= a.v_max * (1 + 1e-6) + 1e-9)
    assert np.all(np.abs(acc) <= a.a_max * (1 + 1e-3) + 1e-6)
    assert res.report["velocity_limit_violations"] == 0
    assert res.report["joint_limit_violations"] == 0
    assert np.all(res.q >= a.q_min) and np.all(res.q <= a.q_max)


def test_run_holds_samples_between_arrivals_and_reports(parts):
    dev = parts[0]
    p = make(parts, sample_hz=50.0)
    ts = np.arange(0, 2.0, 0.02)
    F = dev.forces_from_intent_batch(intents(dev, 2000, 3, 0.8)[::20])
    res = p.run(F, t=ts)
    assert len(res.t) == 1981 and res.fresh.sum() == len(ts)
    assert np.all(np.nonzero(res.fresh)[0] == np.arange(len(ts)) * 20)
    rep = res.report
    for key in ("samples", "mapping", "rcm_error_mm", "tracking_error_mm", "joint_limit_violations",
                "velocity_limit_violations", "faults", "cycle_us"):
        assert key in rep
    assert rep["samples"] == len(ts) and rep["mapping"] == "kinematic"
    assert set(rep["cycle_us"]) >= {"p50", "p99"} and rep["cycle_us"]["p50"] > 0
    snap = p.snapshot()
    snap["q"][:] = 99.0
    assert not np.any(p.out.q == 99.0)              # a copy: the viewer cannot disturb the loop


def test_modes_stage_equals_device_modes_on_a_replay(parts):
    from footteleop.teleop import ModesStage

    dev = parts[0]
    F = subject9().forces[::3]
    iso, ex = ModesStage(dev).batch(F)
    ref = dev.modes_batch(F)
    assert ref.isometric.any(axis=0).all()           # every DOF visits isometric mode
    assert np.array_equal(iso, ref.isometric)
    assert np.allclose(ex, ref.excess, rtol=0, atol=1e-9)

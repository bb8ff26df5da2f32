"""Clutch, deadman, input loss and the sample guard of footteleop.command (synthetic inputs)."""

import math
from dataclasses import replace

import numpy as np
import pytest

from footteleop.command import Command, SampleGuard, load_command_config
from footteleop.config import load_toml
from footteleop.errors import ConfigError
from footteleop.paths import robot_file

CFG = replace(load_command_config(), engage_ramp=0.0, input_timeout=0.1)
HOME = np.full(8, 5.6)
DT = 1e-3
R_HOME = [0.0, 0.0, 0.08, 0.0]


def on_forces(level=1.0):
    f = HOME.copy()
    f[0] += level          # the foot presses: well beyond the deadman release
    return f


def make(**kw):
    c = Command(replace(CFG, **kw), HOME, R_HOME, zero_band=None)
    return c


def drive(c, t0, n, m, excess=np.zeros(4), forces=None, every=1):
    """n cycles from t0; a fresh sample every ``every`` cycles. Returns positions (n, 4), reasons."""
    f = on_forces() if forces is None else forces
    P, why = np.zeros((n, 4)), []
    for k in range(n):
        t = t0 + k * DT
        fresh = k % every == 0
        mk = m(t) if callable(m) else m
        o = c.step(t, np.asarray(mk, float) if fresh else None, excess, np.abs(excess) > 0, f)
        P[k] = o.position
        why.append(o.reason)
    return P, why


def test_starts_held_and_engages_only_on_a_fresh_stream():
    c = make()
    assert not c.engage()                       # no sample yet: nothing to engage on
    P, why = drive(c, 0.0, 10, [0.5, 0, 0, 0])
    assert set(why) == {"disengaged"} and np.allclose(P, R_HOME)
    assert c.engage()
    P, why = drive(c, 0.01, 10, [0.5, 0, 0, 0])
    assert why[-1] == "" and np.allclose(P, R_HOME)   # latched at u = 0.5: nothing moved


def test_clutch_reengage_latches_both_references():
    c = make(start_engaged=True)
    P, _ = drive(c, 0.0, 100, lambda t: [t * 5, 0, 0, 0])        # foot moves right
    moved = P[-1, 0]
    assert moved > 0.05
    c.disengage()
    P, why = drive(c, 0.1, 100, lambda t: [0.5 - (t - 0.1) * 5, 0, 0, 0])   # foot back while open
    assert set(why) == {"disengaged"} and np.allclose(P[:, 0], moved)
    c.engage()
    u_latch = 0.0
    P, why = drive(c, 0.2, 50, lambda t: [u_latch + (t - 0.2) * 2, 0, 0, 0])
    assert why[0] == ""
    # no jump at re-engage: the first cycle is where the arm was, then it follows the foot
    assert abs(P[0, 0] - moved) < 1e-12
    step = np.abs(np.diff(np.vstack([[moved, 0, 0.08, 0], P]), axis=0)).max()
    assert step <= CFG.axes[0].gain * 2 * DT * 1.0001


def test_reengage_while_pushing_isometric_has_no_velocity_step():
    c = Command(replace(CFG, engage_ramp=0.25, start_engaged=True), HOME, R_HOME)
    e = np.array([5.0, 0, 0, 0])
    P, _ = drive(c, 0.0, 10, [1, 0, 0, 0])
    c.disengage()
    drive(c, 0.01, 10, [1, 0, 0, 0], excess=e)
    c.engage()
    P, why = drive(c, 0.02, 400, [1, 0, 0, 0], excess=e)
    V = np.diff(P[:, 0]) / DT
    assert np.abs(np.diff(V)).max() <= CFG.axes[0].rate_max * DT / 0.25 * 1.001
    assert V[-1] > 0.5 * min(CFG.axes[0].rate_max, CFG.axes[0].rate_gain * 5)


def test_deadman_holds_and_resumes_without_jump():
    c = make(start_engaged=True)
    P, _ = drive(c, 0.0, 100, lambda t: [t * 5, 0, 0, 0])
    held = P[-1].copy()
    # foot off: forces at pretension (tiny noise), the mapping output drifts meanwhile
    rng = np.random.default_rng(0)
    off = HOME + rng.normal(0, 0.02, 8)
    P, why = drive(c, 0.1, 600, lambda t: [0.5 + (t - 0.1), 0.3, 0, 0], forces=off)
    k_hold = why.index("deadman")
    assert abs(k_hold * DT - CFG.deadman_hold) < 0.005
    assert np.allclose(P[k_hold:], P[k_hold])            # holds
    assert c.deadman.trips == 1
    # the foot returns: motion resumes from the held pose, no jump
    at = P[-1].copy()
    P, why = drive(c, 0.7, 50, lambda t: [0.2, 0.3, 0, 0])
    assert why[0] == "" and np.allclose(P, at)


def test_input_loss_holds_until_explicit_reengage():
    c = make(start_engaged=True)
    P, _ = drive(c, 0.0, 100, lambda t: [t * 5, 0, 0, 0])
    at = P[-1].copy()
    # samples stop arriving: the law keeps being called every cycle with m=None
    why = []
    for k in range(300):
        o = c.step(0.1 + k * DT)
        why.append(o.reason)
        assert np.allclose(o.position, at, atol=CFG.axes[0].gain * 5 * 0.1)
    assert why[int(CFG.input_timeout / DT) + 5] == "input_loss"
    held = o.position.copy()
    # the stream comes back: still held (no automatic resume)
    P, why = drive(c, 0.4, 200, lambda t: [0.9, 0, 0, 0])
    assert set(why) == {"input_loss"} and np.allclose(P, held)
    assert c.clutch.watchdog.trips == 1
    assert c.engage()
    P, why = drive(c, 0.6, 20, lambda t: [0.9, 0, 0, 0])
    assert why[0] == "" and np.allclose(P, held)        # latched: no jump


def test_rejected_samples_hold_and_are_counted():
    g = SampleGuard(CFG.force_min, CFG.force_max)
    c = make(start_engaged=True)
    drive(c, 0.0, 50, lambda t: [t * 5, 0, 0, 0])
    at = c.out.position.copy()
    bad = [np.full(8, np.nan), np.r_[HOME[:7], np.inf], np.r_[HOME[:7], 500.0], HOME[:7],
           np.ones((2, 8)), "junk", np.r_[HOME[:7], -100.0]]
    t = 0.05
    for f in bad:
        reason = g.step(f, t)
        assert reason is not None
        o = c.step(t, None, fault=True)
        assert o.reason == "fault" and np.array_equal(o.position, at)
        assert np.all(np.isfinite(o.position))
        t += DT
    assert dict(g.faults) == {"nan": 2, "range": 2, "shape": 3}
    assert g.step(HOME, t) is None and g.step(HOME, t) == "time"      # time must advance
    # the next valid sample resumes; the reference is kept (a dropped sample shifts nothing)
    o = c.step(t, np.array([0.25, 0, 0, 0]), np.zeros(4), np.zeros(4, bool), on_forces())
    assert o.reason == ""
    assert abs(o.position[0] - 0.25 * CFG.axes[0].gain) < 1e-12


def test_guard_batch_equals_loop():
    rng = np.random.default_rng(1)
    F = HOME + rng.normal(0, 1, (200, 8))
    F[rng.integers(0, 200, 20), rng.integers(0, 8, 20)] = np.nan
    F[rng.integers(0, 200, 10), 3] = 1e3
    t = np.arange(200) * 0.02
    t[50] = t[49]
    a, b = SampleGuard(), SampleGuard()
    ok = a.batch(F, t)
    assert np.array_equal(ok, [b.step(F[k], t[k]) is None for k in range(200)])
    assert a.faults == b.faults and a.faults["nan"] > 0 and a.faults["range"] > 0


def test_command_batch_equals_loop():
    rng = np.random.default_rng(2)
    n = 1500
    t = np.arange(n) * DT
    m = np.clip(np.cumsum(rng.normal(0, 0.03, (n, 4)), axis=0), -1.3, 1.3)
    ex = np.where(np.abs(m) > 1, (np.abs(m) - 1) * 20 * np.sign(m), 0.0)
    iso = ex != 0
    F = np.tile(on_forces(), (n, 1))
    F[300:700] = HOME                         # deadman in the middle
    fresh = (np.arange(n) % 20) == 0
    fault = np.zeros(n, bool)
    fault[[900, 901, 1200]] = True
    fresh[fault] = False
    a, b = make(start_engaged=True), make(start_engaged=True)
    res = a.batch(t, m, ex, iso, F, fresh, fault)
    for k in range(n):
        o = b.step(t[k], m[k] if fresh[k] else None, ex[k], iso[k], F[k], bool(fault[k]))
        assert np.array_equal(o.position, res["position"][k]) and o.reason == res["reason"][k]
    assert {"", "deadman", "fault"} <= set(res["reason"])


def test_config_units_and_errors(tmp_path):
    c = load_command_config()
    raw = load_toml(robot_file("teleop.toml"))["command"]["axes"]
    assert math.isclose(c.axes[0].gain, math.radians(raw["pan"]["gain_deg"]))
    assert math.isclose(c.axes[2].gain, raw["insertion"]["gain_mm"] * 1e-3)
    assert math.isclose(c.axes[1].rate_gain, math.radians(raw["tilt"]["rate_gain_deg_s_per_Nm"]))
    text = robot_file("teleop.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace('rate_gain_deg_s_per_N = ', 'rate_gain_deg_s_per_Nm = ', 1))
    with pytest.raises(ConfigError, match="rate_gain_deg_s_per_N"):
        load_command_config(bad)
    bad.write_text(text.replace('source = "x"', 'source = "z"'))
    with pytest.raises(ConfigError, match="source"):
        load_command_config(bad)
    lo, hi = np.array([-0.5, -0.1, 0.05, -1.0]), np.array([0.5, 0.1, 0.15, 1.0])
    n = c.with_limits(lo, hi)
    assert n.axes[1].limits == (-0.1, 0.1) and n.axes[2].limits == (0.05, 0.15)

"""Hybrid position/rate law: continuity across the elastic/isometric boundary, limits without
wind-up, deadband shape, batch = loop. Inputs here are synthetic foot trajectories."""

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from footteleop.command import Deadband, HybridLaw, load_command_config
from footteleop.errors import ConfigError

CFG = load_command_config()
DT = 1e-3


def law(**kw):
    a = CFG.arrays()
    a.update(kw)
    return HybridLaw(a["source"], a["sign"], a["gain"], a["rate_gain"], a["rate_max"], a["lo"],
                     a["hi"], engage_ramp=kw.get("ramp", CFG.engage_ramp),
                     limit_brake=CFG.limit_brake, r_init=[0.0, 0.0, 0.08, 0.0])


def push_profile(T=3.0, peak_excess=(6.0, 6.0, 0.8, 0.8)):
    """A foot that moves smoothly (min-jerk) from home to the boundary in 0.5 s, keeps pushing
    (the excess rises from 0 linearly, holds, falls back to 0), then returns home. The device's
    excess is 0 before the stop and continuous from 0 at it, as its contract says."""
    t = np.arange(0.0, T, DT)
    def mj(s):
        s = np.clip(s, 0, 1)
        return 10 * s**3 - 15 * s**4 + 6 * s**5
    m1 = mj(t / 0.5) - mj((t - 2.4) / 0.5)            # 0 -> 1 -> 0
    e1 = np.clip((t - 0.5) / 0.3, 0, 1) * np.clip((2.4 - t) / 0.3, 0, 1)
    m = np.repeat(m1[:, None], 4, axis=1)
    ex = e1[:, None] * np.asarray(peak_excess)[None, :]
    iso = ex > 0
    return t, m, ex, iso


def test_no_jump_at_the_boundary_position_and_velocity():
    L = law()
    L.latch(np.zeros(4), 0.0)
    t, m, ex, iso = push_profile()
    db = Deadband(L.source, np.zeros((4, 2)))
    R, W = L.batch(db.batch(m), ex, t, DT)
    V = np.diff(R, axis=0) / DT                      # command velocity, per coordinate
    dV = np.abs(np.diff(V, axis=0))
    k_in = np.searchsorted(t, 0.5)                   # foot reaches the stop
    k_out = np.searchsorted(t, 2.4)                  # foot leaves it
    assert iso[k_in + 1].all() and not iso[k_in - 1].any()
    # The largest velocity change in one cycle anywhere near the two transitions is of the order
    # of the smooth parts' acceleration times dt, not a jump: compare to the velocity scale.
    vscale = np.abs(V).max(axis=0)
    for k in (k_in, k_out):
        win = slice(k - 20, k + 20)
        assert np.all(dV[win].max(axis=0) < 0.02 * vscale), (k, dV[win].max(axis=0), vscale)
    # and the rate part really drove the coordinates beyond the elastic displacement
    assert np.all(R[k_out] - R[k_in] > 0.1 * CFG.arrays()["gain"])


def test_position_in_elastic_mode_is_gain_times_foot_command():
    L = law()
    L.latch(np.zeros(4), 0.0)
    r0 = L.r.copy()
    u = np.array([0.3, -0.5, 0.7, -0.2])
    r, w = L.step(u, np.zeros(4), 0.1, DT)
    g = CFG.arrays()["gain"] * CFG.arrays()["sign"]
    assert np.allclose(r, np.clip(r0 + g * u, CFG.arrays()["lo"], CFG.arrays()["hi"]))
    assert np.all(w == 0)


def test_rate_integrates_excess_with_gain_and_clamp():
    L = law(ramp=0.0)
    L.latch(np.zeros(4), 0.0)
    a = CFG.arrays()
    e = np.array([1.0, 0.1, 0.05, 0.02])              # small: below the clamps, far from limits
    r0 = L.r.copy()
    n = 200
    for k in range(n):
        L.step(np.zeros(4), e, k * DT, DT)
    expect = r0 + n * DT * a["sign"] * a["rate_gain"] * e[a["source"]]
    assert np.allclose(L.r, expect, rtol=1e-9, atol=1e-12)
    # a huge excess is clamped to rate_max
    L.latch(np.zeros(4), 1.0)
    r, w = L.step(np.zeros(4), np.full(4, 1e6), 1.0, DT)
    assert np.all(np.abs(w) <= a["rate_max"] + 1e-12)


def test_limits_without_windup():
    """Isometric rate held for 20 s into the upper limits, then reversed: the command never
    passes the limit, and backs off on the very first cycle of the reversed push."""
    L = law(ramp=0.0)
    L.latch(np.zeros(4), 0.0)
    a = CFG.arrays()
    e_out = np.array([20.0, 20.0, 5.0, 5.0])          # saturates every rate
    t = 0.0
    for k in range(20000):
        L.step(np.zeros(4), e_out, t, DT)
        assert np.all(L.r <= a["hi"] + 1e-12)
        t += DT
    assert np.allclose(L.r, a["hi"], atol=1e-3 * (a["hi"] - a["lo"]))
    r_at = L.r.copy()
    L.step(np.zeros(4), -e_out, t, DT)
    assert np.all(L.r < r_at)                          # immediate back-off: nothing wound up
    # and the approach was smooth: no velocity step when the limit was reached
    L2 = law(ramp=0.0)
    L2.latch(np.zeros(4), 0.0)
    R, W = L2.batch(np.zeros((6000, 4)), np.tile(e_out, (6000, 1)), np.arange(6000) * DT, DT)
    dW = np.abs(np.diff(W, axis=0)).max(axis=0)
    assert np.all(dW <= a["rate_max"] * DT / CFG.limit_brake * 1.01 + 1e-12)


def test_engage_ramp_no_velocity_step():
    L = law()
    L.latch(np.zeros(4), 0.0)
    e = np.array([20.0, 20.0, 5.0, 5.0])
    r, w = L.step(np.zeros(4), e, 0.0, DT)
    assert np.all(w == 0)                              # latched while pushing: rate starts at 0
    r, w = L.step(np.zeros(4), e, DT, DT)
    assert np.all(np.abs(w) <= CFG.arrays()["rate_max"] * DT / CFG.engage_ramp + 1e-12)


def test_batch_equals_loop():
    rng = np.random.default_rng(3)
    n = 500
    u = np.clip(np.cumsum(rng.normal(0, 0.05, (n, 4)), axis=0), -1, 1)
    e = np.maximum(np.cumsum(rng.normal(0, 0.3, (n, 4)), axis=0), 0) * rng.choice([-1, 1], 4)
    t = np.arange(n) * DT
    A, B = law(), law()
    A.latch(np.zeros(4), 0.0)
    B.latch(np.zeros(4), 0.0)
    R, W = A.batch(u, e, t, DT)
    for k in range(n):
        r, w = B.step(u[k], e[k], t[k], DT)
        assert np.array_equal(r, R[k]) and np.array_equal(w, W[k])


@settings(max_examples=200, deadline=None)
@given(lo=st.floats(-0.6, 0.0), hi=st.floats(0.0, 0.6), m=st.floats(-3, 3),
       h=st.floats(1e-7, 1e-3))
def test_deadband_continuous_and_onto(lo, hi, m, h):
    db = Deadband([0, 1, 2, 3], [[lo, hi]] * 4)
    x = np.full(4, m)
    u1 = db.step(x).copy()
    u2 = db.step(x + h).copy()
    lip = 1.0 / min(1 - hi, 1 + lo)                    # slope of the stretched part
    assert np.all(np.abs(u2 - u1) <= lip * h * (1 + 1e-9) + 1e-15)
    assert np.all(np.abs(u1) <= 1)
    if lo <= m <= hi:
        assert np.all(u1 == 0)
    assert np.allclose(db.step(np.ones(4)), 1) and np.allclose(db.step(-np.ones(4)), -1)
    assert np.array_equal(db.batch(np.array([x, x + h])), np.array([u1, u2]))


def test_deadband_from_zero_band_and_errors():
    zb = np.array([[-0.3, 0.3], [-0.2, 0.25], [-0.4, 0.4], [-0.35, 0.4]])
    db = Deadband.from_config(CFG.axes, zb, 0.5)
    # coordinate order (pan, tilt, insertion, roll) <- sources (x, theta, y, phi)
    assert np.allclose(db.hi, 0.5 * zb[[0, 3, 1, 2], 1])
    fixed = [replace(a, deadband=0.1) for a in CFG.axes]
    assert np.allclose(Deadband.from_config(fixed, zb).hi, 0.1)
    with pytest.raises(ConfigError):
        Deadband([0, 1, 2, 3], [[-0.3, 1.0]] * 4)
    with pytest.raises(ConfigError):
        Deadband.from_config(CFG.axes, np.zeros((3, 2)))


def test_no_brake_zone_is_a_hard_stop_without_nan():
    """limit_brake = 0: pushing outward at a limit holds the reference on it; pushing inward
    backs out. (With the reference exactly on the limit, 0 * inf = NaN used to fall through the
    comparisons and drive the reference inward at full rate while the foot pushed outward.)"""
    a = CFG.arrays()
    hl = HybridLaw(a["source"], a["sign"], a["gain"], a["rate_gain"], a["rate_max"], a["lo"],
                   a["hi"], engage_ramp=0.0, limit_brake=0.0, r_init=[0.0, 0.0, 0.08, 0.0])
    hl.r[:] = a["hi"]
    hl.latch(np.zeros(4), 0.0)  # reference exactly on the upper limit
    u = np.zeros(4)
    out = np.zeros(4)
    for j, src in enumerate(np.asarray(a["source"], int)):
        out[src] = np.sign(hl.sk[j])  # excess that drives coordinate j toward its upper limit
    for k in range(50):  # push outward, then back inward
        ex = out * (5.0 if k < 25 else -5.0)
        r, w = hl.step(u, ex, k * DT, DT)
        assert np.all(np.isfinite(r)) and np.all(np.isfinite(w))
        assert np.all(r <= np.asarray(a["hi"]) + 1e-15) and np.all(r >= np.asarray(a["lo"]) - 1e-15)
        if k < 25:
            assert np.allclose(r, a["hi"], rtol=0, atol=1e-12), (k, r)
    assert np.all(r < np.asarray(a["hi"]))  # backing out of the limit still works

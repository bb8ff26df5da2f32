"""Signal stages: step/batch identity (hypothesis), tare, moving average, One Euro, z-score."""

import json

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import arrays

from footteleop.errors import FootTeleopError, ForceError
from footteleop.signal import (
    MovingAverage, OneEuro, SignalError, Tare, ZScore, centered_moving_average, find_rest,
    speed, static_mask,
)

finite = st.floats(-50, 50, allow_nan=False, allow_infinity=False)


def batches(max_n=60):
    return st.integers(1, 4).flatmap(
        lambda c: arrays(float, st.tuples(st.integers(0, max_n), st.just(c)), elements=finite))


def stepped(stage, X):
    return np.array([stage.step(x) for x in X]).reshape(X.shape)


# ---- step == batch ---------------------------------------------------------------------------
@settings(max_examples=60, deadline=None)
@given(X=batches(), w=st.integers(1, 12), split=st.integers(0, 60))
def test_moving_average_step_equals_batch(X, w, split):
    a, b = MovingAverage(w), MovingAverage(w)
    Ys = stepped(a, X)
    # batch in two chunks: checks that batch continues from (and leaves) the stepped state
    k = min(split, X.shape[0])
    Yb = np.vstack([b.batch(X[:k]), b.batch(X[k:])]) if X.shape[0] else b.batch(X)
    np.testing.assert_allclose(Yb, Ys, rtol=0, atol=1e-12)
    if X.shape[0]:
        x = np.ones(X.shape[1])
        np.testing.assert_allclose(a.step(x), b.step(x), atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(X=batches(), mc=st.floats(0.1, 5), beta=st.floats(0, 3), split=st.integers(0, 60))
def test_one_euro_step_equals_batch_bitwise(X, mc, beta, split):
    a, b = OneEuro(50, mc, beta), OneEuro(50, mc, beta)
    Ys = stepped(a, X)
    k = min(split, X.shape[0])
    Yb = np.vstack([b.batch(X[:k]), b.batch(X[k:])])
    np.testing.assert_array_equal(Yb, Ys)


@settings(max_examples=40, deadline=None)
@given(X=batches(80), w=st.integers(2, 10), split=st.integers(0, 80), std_max=st.floats(0.01, 30))
def test_tare_step_equals_batch(X, w, split, std_max):
    a, b = Tare(w, std_max, std_max), Tare(w, std_max, std_max)
    Ys = stepped(a, X)
    k = min(split, X.shape[0])
    Yb = np.vstack([b.batch(X[:k]), b.batch(X[k:])])
    np.testing.assert_array_equal(Yb, Ys)
    assert a.ready == b.ready


@settings(max_examples=40, deadline=None)
@given(X=batches())
def test_zscore_step_equals_transform(X):
    if X.shape[0] < 2 or np.any(X.std(axis=0) < 1e-6):
        return
    z = ZScore().fit(X)
    np.testing.assert_array_equal(z.batch(X), stepped(z, X))


# ---- moving average --------------------------------------------------------------------------
def test_moving_average_values_and_delay():
    X = np.arange(12.0)[:, None]
    Y = MovingAverage(9).batch(X)
    assert Y[0, 0] == 0 and Y[1, 0] == 0.5  # growing window during warm-up
    np.testing.assert_allclose(Y[8:, 0], X[8:, 0] - 4)  # ramp lags by (w-1)/2 = 4 samples
    s = np.r_[np.zeros(20), np.ones(20)][:, None]
    Ys = MovingAverage(9).batch(s)[:, 0]
    assert np.argmax(Ys >= 0.5) - 20 == 4  # the paper's 80 ms at 50 Hz
    assert MovingAverage(9).delay_samples == 4


def test_moving_average_no_drift_long_run():
    rng = np.random.default_rng(1)
    X = 1e3 + rng.normal(0, 1, (20000, 2))
    m = MovingAverage(9)
    Yb = m.batch(X)
    ref = np.array([X[k - 8 : k + 1].mean(axis=0) for k in range(19990, 20000)])
    np.testing.assert_allclose(Yb[-10:], ref, atol=1e-11)


def test_centered_moving_average():
    X = np.arange(20.0)[:, None] ** 2
    Y = centered_moving_average(X, 9)
    np.testing.assert_allclose(Y[10, 0], X[6:15, 0].mean())
    np.testing.assert_allclose(Y[0, 0], X[0:5, 0].mean())  # shrinking window at the ends
    np.testing.assert_allclose(Y[-1, 0], X[-5:, 0].mean())
    lin = np.arange(30.0)[:, None]
    np.testing.assert_allclose(centered_moving_average(lin, 9)[4:-4], lin[4:-4])  # no delay


# ---- One Euro --------------------------------------------------------------------------------
def test_one_euro_is_ema_when_beta_zero():
    rng = np.random.default_rng(0)
    x = rng.normal(size=200)
    f = OneEuro(50, min_cutoff=2.0, beta=0.0)
    y = f.batch(x[:, None])[:, 0]
    a = 2 * np.pi * 2 / (2 * np.pi * 2 + 50)
    ref = np.empty_like(x)
    ref[0] = x[0]
    for k in range(1, len(x)):
        ref[k] = ref[k - 1] + a * (x[k] - ref[k - 1])
    np.testing.assert_allclose(y, ref, rtol=1e-12)
    assert f.rest_delay_samples() == pytest.approx((1 - a) / a)


def test_one_euro_beta_reduces_lag_on_ramp():
    r = np.arange(100) * 0.2  # 10 N/s at 50 Hz
    slow = OneEuro(50, 1.0, 0.0).batch(r[:, None])[-1, 0]
    fast = OneEuro(50, 1.0, 1.0).batch(r[:, None])[-1, 0]
    assert r[-1] - fast < 0.5 * (r[-1] - slow)


def test_one_euro_bad_params():
    with pytest.raises(SignalError):
        OneEuro(0)
    with pytest.raises(SignalError):
        OneEuro(50, beta=-1)
    f = OneEuro(50)
    f.step(np.zeros(3))
    with pytest.raises(SignalError, match="expected"):
        f.step(np.zeros(4))


# ---- tare ------------------------------------------------------------------------------------
def _block(seed=0):
    """Synthetic: 0.3 s of foot settling, 1 s rest at f0, then a movement."""
    rng = np.random.default_rng(seed)
    f0 = np.array([5.6, 5.6, 5.6, 5.6, 5.6, 5.6, 10.0, 12.0])
    settle = f0 + np.linspace(3, 0, 15)[:, None] * np.ones(8)
    rest = np.tile(f0, (50, 1))
    move = f0 + np.linspace(0, 4, 40)[:, None] * np.ones(8)
    X = np.vstack([settle, rest, move]) + rng.normal(0, 0.05, (105, 8))
    return X, f0


def test_tare_finds_home_and_subtracts():
    X, f0 = _block()
    s = find_rest(X)
    assert 10 <= s <= 20
    t = Tare()
    Y = t.batch(X)
    assert t.ready
    np.testing.assert_allclose(t.home, f0, atol=0.05)
    k = s + t.window - 1  # first tared sample
    assert np.all(Y[:k] == 0) and np.any(Y[k] != 0)
    np.testing.assert_allclose(Y[k:], X[k:] - t.home)


def test_tare_fit_and_no_rest_error():
    X, f0 = _block()
    t = Tare().fit(X)
    np.testing.assert_allclose(t.home, f0, atol=0.05)
    moving = np.cumsum(np.ones((100, 8)), axis=0)
    with pytest.raises(ForceError, match="no rest window"):
        Tare().fit(moving)
    with pytest.raises(FootTeleopError, match="within 30 samples"):
        Tare(max_wait=30).batch(moving)


def test_retare_and_set_home():
    X, _ = _block()
    t = Tare()
    t.batch(X)
    t.retare()
    assert not t.ready
    assert np.all(t.step(X[-1]) == 0)
    t.set_home(np.ones(8))
    np.testing.assert_allclose(t.step(X[-1]), X[-1] - 1)
    t2 = Tare(f0=np.zeros(8))
    assert t2.ready
    np.testing.assert_array_equal(t2.step(X[0]), X[0])
    assert Tare.for_rate(1000).window == 500


# ---- z-score ---------------------------------------------------------------------------------
def test_zscore_fit_roundtrip_and_errors():
    rng = np.random.default_rng(3)
    X = rng.normal([1, 2, 3], [0.5, 2, 4], (500, 3))
    z = ZScore().fit(X)
    Z = z.transform(X)
    np.testing.assert_allclose(Z.mean(axis=0), 0, atol=1e-12)
    np.testing.assert_allclose(Z.std(axis=0), 1, atol=1e-12)
    z2 = ZScore.from_dict(json.loads(json.dumps(z.to_dict())))
    np.testing.assert_array_equal(z2.transform(X), Z)
    X[:, 1] = 7.0
    with pytest.raises(SignalError, match=r"channel\(s\) \[1\]"):
        ZScore().fit(X)
    ze = ZScore(eps=1e-3).fit(X)
    np.testing.assert_allclose(ze.transform(X)[:, 1], 0)
    with pytest.raises(SignalError, match="not fitted"):
        ZScore().step(np.zeros(3))
    with pytest.raises(SignalError):
        ZScore.from_dict({"mean": [0, 0], "std": [1, 0]})


# ---- static mask -----------------------------------------------------------------------------
def test_static_mask():
    fs = 50.0
    t = np.arange(100) / fs
    P = np.zeros((100, 4))
    P[50:, 1] = 0.01 * (t[50:] - t[50])  # 0.01 m/s forward from sample 50
    m = static_mask(P, fs)
    assert m[:49].all() and not m[51:].any()
    np.testing.assert_allclose(speed(P, fs)[60], 0.01)
    P[:, 3] = 0.004 * t  # below threshold alone, above it combined with y
    assert not static_mask(P, fs)[60] and static_mask(P, fs)[10]
    with pytest.raises(SignalError):
        static_mask(P[:1], fs)

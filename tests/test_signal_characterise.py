"""characterise(): delay/jitter numbers for filters (synthetic, seeded)."""

import numpy as np
import pytest

from footteleop.signal import MovingAverage, OneEuro, SignalError, characterise


def test_moving_average_known_numbers():
    r = characterise(lambda fs: MovingAverage(9), 50, trials=5)
    assert r["step_delay_samples"] == 4 and r["step_delay_s"] == pytest.approx(0.08)
    assert r["rest_lag_s"] == pytest.approx(0.08, abs=1e-9)  # antithetic pair: exact for linear
    assert r["moving_lag_s"] == pytest.approx(0.08, abs=0.01)
    assert r["rest_jitter_sd"] == pytest.approx(0.05 / 3, rel=0.1)  # sd / sqrt(9)
    assert r["synthetic"] is True


def test_one_euro_beats_moving_average_at_50hz():
    ma = characterise(lambda fs: MovingAverage(9), 50, trials=5, step=1.0)
    oe = characterise(lambda fs: OneEuro(fs), 50, trials=5, step=1.0)
    assert oe["step_delay_s"] < ma["step_delay_s"]
    assert oe["moving_lag_s"] < 0.5 * ma["moving_lag_s"]
    assert oe["rest_jitter_sd"] <= 1.1 * ma["rest_jitter_sd"]


def test_deterministic_and_errors():
    f = lambda fs: OneEuro(fs)
    a = characterise(f, 50, trials=2, rest_duration=5, ramp_duration=5)
    b = characterise(f, 50, trials=2, rest_duration=5, ramp_duration=5)
    assert a == b
    with pytest.raises(SignalError):
        characterise(f, 0)
    with pytest.raises(SignalError, match="never reached"):
        characterise(lambda fs: OneEuro(fs, 0.01, 0.0), 50, trials=1, after=0.2)


def test_step_out_argument_no_new_array():
    f = OneEuro(1000)
    out = np.empty(8)
    assert f.step(np.ones(8), out=out) is out
    m = MovingAverage(9)
    assert m.step(np.ones(8), out=out) is out

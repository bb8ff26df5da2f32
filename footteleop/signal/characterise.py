"""Delay and jitter of a filter under load-cell noise: the numbers ``footteleop bench`` reports.

For a filter built by ``filter_factory(fs)`` (a stage with ``batch`` on (n, 1) arrays), on
synthetic single-channel signals (white Gaussian sensor noise of ``noise_sd`` N):

* **step delay** - the input jumps by ``step`` N at sample k0 after ``settle`` s at rest; the
  delay is (k50 - k0) / fs where k50 is the first sample whose output reaches ``step / 2``. The
  median and mean over ``trials`` noise realisations are reported (a noiseless causal boxcar of
  9 gives exactly 4 samples, the paper's 80 ms at 50 Hz).
* **rest jitter** - sd of the output on ``rest_duration`` s of pure noise (the first second
  skipped as warm-up), N. The input's sd is ``noise_sd``; a boxcar of w divides it by sqrt(w).
* **rest lag** - the group delay at rest measured on a slow ramp (``ramp`` N/s) plus noise:
  mean(ramp(t) - y(t)) / ramp, s, averaged over an antithetic pair (+noise, -noise), which
  cancels the noise exactly for a linear filter. For a linear filter this is its DC group delay
  (boxcar: (w - 1) / 2 samples); for the One Euro filter it includes the noise-raised cut-off.
* **moving lag** - the same on a movement-speed ramp (``move_ramp`` N/s, default 10 N/s: the
  4 N of a 2 cm spring stroke in 0.4 s), measured over its second half-second after ``settle`` s
  of rest. This is the lag the operator feels while moving; the One Euro filter's adaptive
  cut-off is meant to shrink it.

Everything here is synthetic by construction and seeded (``seed``): the same call gives the same
numbers.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ._base import SignalError


def characterise(
    filter_factory: Callable[[float], object],
    fs: float,
    noise_sd: float = 0.05,
    step: float = 2.0,
    trials: int = 20,
    settle: float = 2.0,
    after: float = 1.0,
    ramp: float = 0.05,
    ramp_duration: float = 30.0,
    rest_duration: float = 30.0,
    move_ramp: float = 10.0,
    seed: int = 0,
) -> dict:
    """Step delay (50 %), rest jitter sd and rest lag of ``filter_factory(fs)`` at rate ``fs``.

    Returns a JSON-serialisable dict: ``fs``, ``noise_sd`` (N), ``step`` (N),
    ``step_delay_s`` (median over trials), ``step_delay_mean_s``, ``step_delay_samples``
    (median), ``rest_jitter_sd`` (N), ``jitter_ratio`` (rest_jitter_sd / noise_sd),
    ``rest_lag_s``, ``move_ramp`` (N/s), ``moving_lag_s`` (median over trials),
    ``synthetic`` (True).
    """
    if not fs > 0:
        raise SignalError(f"characterise: fs={fs!r} must be positive (Hz)")
    if trials < 1 or step == 0:
        raise SignalError("characterise: need trials >= 1 and a non-zero step (N)")
    rng = np.random.default_rng(seed)
    n0 = int(round(settle * fs))
    n1 = int(round(after * fs))
    delays = []
    for _ in range(trials):
        x = np.zeros(n0 + n1)
        x[n0:] = step
        x += rng.normal(0.0, noise_sd, x.shape)
        y = np.asarray(filter_factory(fs).batch(x[:, None]))[:, 0]
        reached = np.nonzero(np.sign(step) * (y[n0:] - step / 2) >= 0)[0]
        delays.append(reached[0] if reached.size else np.nan)
    delays = np.asarray(delays, float)
    if np.isnan(delays).any():
        raise SignalError(
            f"characterise: the output never reached 50 % of the step within {after} s; "
            "increase 'after' or check the filter"
        )

    # rest jitter: pure noise, skipping 1 s of warm-up
    nw = int(round(1.0 * fs))
    x = rng.normal(0.0, noise_sd, nw + int(round(rest_duration * fs)))
    jitter = float(np.std(np.asarray(filter_factory(fs).batch(x[:, None]))[nw:, 0]))

    # rest lag: slow ramp + antithetic noise pair, steady-state part only (skip the first 10 %)
    nr = int(round(ramp_duration * fs))
    r = ramp * np.arange(nr) / fs
    e = rng.normal(0.0, noise_sd, nr)
    k = nr // 10
    lags = []
    for sgn in (1.0, -1.0):
        y = np.asarray(filter_factory(fs).batch((r + sgn * e)[:, None]))[:, 0]
        lags.append(np.mean(r[k:] - y[k:]) / ramp)
    rest_lag = float(np.mean(lags))

    # moving lag: settle at rest, then a 1 s ramp at movement speed; lag over its second half
    nm = int(round(1.0 * fs))
    rm = np.concatenate([np.zeros(n0), move_ramp * np.arange(1, nm + 1) / fs])
    lags = []
    for _ in range(trials):
        e = rng.normal(0.0, noise_sd, rm.shape)
        y = np.asarray(filter_factory(fs).batch((rm + e)[:, None]))[:, 0]
        lags.append(np.mean(rm[n0 + nm // 2 :] - y[n0 + nm // 2 :]) / move_ramp)
    moving_lag = float(np.median(lags))

    med = float(np.median(delays))
    return {
        "fs": float(fs),
        "noise_sd": float(noise_sd),
        "step": float(step),
        "step_delay_samples": med,
        "step_delay_s": med / fs,
        "step_delay_mean_s": float(np.mean(delays)) / fs,
        "rest_jitter_sd": jitter,
        "jitter_ratio": jitter / noise_sd if noise_sd > 0 else float("nan"),
        "rest_lag_s": rest_lag,
        "move_ramp": float(move_ramp),
        "moving_lag_s": moving_lag,
        "synthetic": True,
    }

"""Moving-average smoothing, the paper's baseline (section V-B: window 9 at 50 Hz).

Causal form (streaming and ``batch``): ``y[k] = (1/m) * sum_{j=k-m+1..k} x[j]`` with
``m = min(k+1, window)``: during the first ``window - 1`` samples the mean of all samples seen so
far (growing window), afterwards the last ``window`` samples.

Delay: a causal boxcar of ``w`` samples has constant group delay ``(w - 1) / 2`` samples; a step
reaches 50 % after ``(w - 1) / 2`` samples too (first sample at or above half). For the paper's
w = 9 at 50 Hz this is 4 samples = 80 ms, which the live loop would pay on every command. The
paper smoothed *offline*, where a centred window has no delay: :func:`centered_moving_average`
reproduces that (MATLAB ``movmean``-style shrinking window at the ends) for offline analysis.
"""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from ._base import SignalError, as_batch, as_sample


class MovingAverage:
    """Causal moving average over ``window`` samples, per channel.

    Streaming keeps a ring buffer (window, c) and sums it at every step (no running sum, so no
    round-off drift over long sessions). ``batch`` sums sliding windows; both agree to ~1e-15
    relative (only the summation order differs).
    """

    def __init__(self, window: int = 9):
        if int(window) != window or window < 1:
            raise SignalError(f"MovingAverage: window {window!r} must be a positive integer")
        self.window = int(window)
        self._c: int | None = None
        self.reset()

    @property
    def delay_samples(self) -> float:
        """Group delay (window - 1) / 2, in samples."""
        return (self.window - 1) / 2

    def reset(self) -> None:
        """Forget every sample seen (channel count is re-learnt from the next sample)."""
        self._c = None
        self._buf: np.ndarray | None = None
        self._acc: np.ndarray | None = None
        self._pos = 0  # next slot to write in the ring buffer
        self._n = 0  # number of valid rows, <= window

    def _alloc(self, c: int) -> None:
        self._c = c
        self._buf = np.zeros((self.window, c))
        self._acc = np.zeros(c)

    def step(self, sample, out: np.ndarray | None = None) -> np.ndarray:
        """Filter one sample (c,) -> (c,)."""
        x = as_sample(sample, self._c, "MovingAverage.step")
        if self._buf is None:
            self._alloc(x.shape[0])
        self._buf[self._pos] = x
        self._pos = (self._pos + 1) % self.window
        if self._n < self.window:
            self._n += 1
        np.add.reduce(self._buf[: self._n], axis=0, out=self._acc)
        if out is None:
            return self._acc / self._n
        np.divide(self._acc, self._n, out=out)
        return out

    def _history(self) -> np.ndarray:
        """The last min(n, window - 1) samples in chronological order."""
        h = min(self._n, self.window - 1)
        if self._buf is None or h == 0:
            return np.zeros((0, self._c or 0))
        idx = (self._pos - h + np.arange(h)) % self.window
        return self._buf[idx]

    def batch(self, samples) -> np.ndarray:
        """Filter (n, c) -> (n, c), continuing from the current state."""
        X = as_batch(samples, self._c, "MovingAverage.batch")
        n, c = X.shape
        if self._buf is None:
            self._alloc(c)
        if n == 0:
            return np.zeros((0, c))
        w, n0 = self.window, self._n
        H = np.concatenate([self._history(), X])
        h = H.shape[0] - n  # history rows in front of X
        Y = np.empty((n, c))
        # warm-up outputs (fewer than w samples seen in total): mean of everything seen
        k_full = max(0, w - 1 - n0)  # first k whose window is full
        for k in range(min(k_full, n)):
            m = n0 + k + 1
            Y[k] = H[h + k - m + 1 : h + k + 1].sum(axis=0) / m
        if k_full < n:
            # window ending at H-row j starts at j - w + 1; here j = h + k
            S = sliding_window_view(H, w, axis=0)  # (len(H) - w + 1, c, w)
            start = h + k_full - w + 1
            Y[k_full:] = S[start : start + n - k_full].sum(axis=-1) / w
        # leave the state as if the samples had been stepped
        tail = H[-min(H.shape[0], w) :]
        self._buf[: tail.shape[0]] = tail
        self._n = min(n0 + n, w)
        self._pos = tail.shape[0] % w
        return Y


def centered_moving_average(samples, window: int = 9) -> np.ndarray:
    """Offline, zero-delay moving average (n, c) -> (n, c): the paper's offline smoothing.

    ``y[k]`` is the mean of ``x[k-h .. k+h]``, h = window // 2 (for even windows the extra sample
    is taken from the past), clipped at the ends of the record (shrinking window). Not causal:
    for recordings only, never for the live loop.
    """
    X = as_batch(samples, None, "centered_moving_average")
    if int(window) != window or window < 1:
        raise SignalError(f"centered_moving_average: window {window!r} must be a positive integer")
    n = X.shape[0]
    before, after = int(window) // 2, (int(window) - 1) // 2
    C = np.vstack([np.zeros((1, X.shape[1])), np.cumsum(X, axis=0)])
    k = np.arange(n)
    lo = np.clip(k - before, 0, n)
    hi = np.clip(k + after + 1, 0, n)
    return (C[hi] - C[lo]) / (hi - lo)[:, None]

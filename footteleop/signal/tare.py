"""Tare: subtract the home pretensions f0 (eq. ICA: f = f_c - f_0; eq. 7: f_i = f_ci - f_0i).

The paper takes "the actual initial position of the foot for each consecutive operation" as the
calibrated home (section V-B). Here f0 is the mean of the first *rest window* of a block:
``window`` consecutive samples in which, for every channel,

* std (ddof 0) <= ``std_max`` (N), and
* drift = |mean of the last half - mean of the first half| <= ``drift_max`` (N).

Defaults (25 samples = 0.5 s at 50 Hz, 0.15 N, 0.1 N) suit load cells with ~0.05 N noise; at
other rates use ``Tare.for_rate(fs)`` to keep 0.5 s. Streaming: until a rest window has been seen
the output is zeros (``ready`` is False; no motion is commanded while taring); from the sample
that completes the rest window on, ``f - f0``. ``retare()`` starts over on the next samples.
"""

from __future__ import annotations

import numpy as np

from ._base import SignalError, as_batch, as_sample


def _rest_stats(W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-channel std and half-window drift of a window W (m, c), chronological."""
    h = W.shape[0] // 2
    drift = np.abs(W[-h:].mean(axis=0) - W[:h].mean(axis=0))
    return W.std(axis=0), drift


def find_rest(samples, window: int = 25, std_max: float = 0.15, drift_max: float = 0.1) -> int:
    """Start index of the first rest window in ``samples`` (n, c); SignalError if there is none."""
    X = as_batch(samples, None, "find_rest")
    _check(window, std_max, drift_max)
    best = (np.inf, -1, -1)  # worst-channel excess over threshold, for the message
    for s in range(0, X.shape[0] - window + 1):
        sd, drift = _rest_stats(X[s : s + window])
        if np.all(sd <= std_max) and np.all(drift <= drift_max):
            return s
        excess = np.maximum(sd / std_max, drift / drift_max)
        if excess.max() < best[0]:
            best = (excess.max(), s, int(excess.argmax()))
    where = f"; quietest window at sample {best[1]}, channel {best[2]}" if best[1] >= 0 else ""
    raise SignalError(
        f"no rest window of {window} samples (std <= {std_max} N, drift <= {drift_max} N) "
        f"in {X.shape[0]} samples{where}: hold the foot still at home at the block start, "
        "or raise std_max/drift_max"
    )


def _check(window, std_max, drift_max):
    if int(window) != window or window < 2:
        raise SignalError(f"Tare: window {window!r} must be an integer >= 2 (samples)")
    if not (std_max > 0 and drift_max > 0):
        raise SignalError("Tare: std_max and drift_max must be positive (N)")


class Tare:
    """Home-pretension removal f -> f - f0 with rest detection (streaming and batch)."""

    def __init__(
        self,
        window: int = 25,
        std_max: float = 0.15,
        drift_max: float = 0.1,
        max_wait: int | None = None,
        f0=None,
    ):
        _check(window, std_max, drift_max)
        self.window = int(window)
        self.std_max = float(std_max)
        self.drift_max = float(drift_max)
        #: raise SignalError if no rest window is complete after this many samples (None: wait)
        self.max_wait = max_wait
        self._f0_init = None if f0 is None else as_sample(f0, None, "Tare(f0=...)").copy()
        self.reset()

    @classmethod
    def for_rate(cls, fs: float, duration: float = 0.5, **kw) -> "Tare":
        """A Tare whose rest window lasts ``duration`` s at sample rate ``fs``."""
        return cls(window=max(2, int(round(duration * fs))), **kw)

    # -- state ---------------------------------------------------------------------------------
    def reset(self) -> None:
        """Back to the constructed state (f0 as given to the constructor, else not tared)."""
        self._f0 = None if self._f0_init is None else self._f0_init.copy()
        self._c = None if self._f0 is None else self._f0.shape[0]
        self._buf = None
        self._pos = 0
        self._n = 0
        self._waited = 0

    def retare(self) -> None:
        """Forget f0; the next rest window (from the next sample on) sets a new one."""
        self._f0 = None
        self._buf = None
        self._pos = self._n = self._waited = 0

    def set_home(self, f0) -> None:
        """Use the given pretensions f0 (c,) N from now on."""
        self._f0 = as_sample(f0, self._c, "Tare.set_home").copy()
        self._c = self._f0.shape[0]

    @property
    def ready(self) -> bool:
        """True once f0 is known."""
        return self._f0 is not None

    @property
    def home(self) -> np.ndarray | None:
        """f0 (c,) in N, or None before the first rest window."""
        return None if self._f0 is None else self._f0.copy()

    def fit(self, samples) -> "Tare":
        """Offline: f0 from the first rest window of ``samples`` (SignalError if none)."""
        X = as_batch(samples, self._c, "Tare.fit")
        s = find_rest(X, self.window, self.std_max, self.drift_max)
        self.set_home(X[s : s + self.window].mean(axis=0))
        return self

    # -- processing ----------------------------------------------------------------------------
    def _accumulate(self, x: np.ndarray) -> None:
        if self._buf is None:
            self._c = x.shape[0]
            self._buf = np.zeros((self.window, self._c))
        self._buf[self._pos] = x
        self._pos = (self._pos + 1) % self.window
        self._n = min(self._n + 1, self.window)
        self._waited += 1
        if self._n == self.window:
            W = np.roll(self._buf, -self._pos, axis=0)  # chronological (only while taring)
            sd, drift = _rest_stats(W)
            if np.all(sd <= self.std_max) and np.all(drift <= self.drift_max):
                self._f0 = W.mean(axis=0)
                return
        if self.max_wait is not None and self._waited > self.max_wait:
            raise SignalError(
                f"Tare: no rest window of {self.window} samples (std <= {self.std_max} N, "
                f"drift <= {self.drift_max} N) within {self.max_wait} samples: hold the foot "
                "still at home, or raise std_max/drift_max/max_wait"
            )

    def step(self, sample, out: np.ndarray | None = None) -> np.ndarray:
        """One sample (c,) N -> f - f0 (zeros until tared)."""
        x = as_sample(sample, self._c, "Tare.step")
        if self._f0 is None:
            self._accumulate(x)
        if out is None:
            out = np.empty_like(x)
        if self._f0 is None:
            out[:] = 0.0
        else:
            np.subtract(x, self._f0, out=out)
        return out

    def batch(self, samples) -> np.ndarray:
        """(n, c) -> (n, c), identical to stepping: zeros until the rest window completes."""
        X = as_batch(samples, self._c, "Tare.batch")
        Y = np.zeros_like(X)
        k = 0
        while self._f0 is None and k < X.shape[0]:
            self._accumulate(X[k])
            if self._f0 is not None:
                break
            k += 1
        if self._f0 is not None:
            Y[k:] = X[k:] - self._f0
        return Y

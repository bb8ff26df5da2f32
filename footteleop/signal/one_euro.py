"""One Euro filter (Casiez, Roussel, Vogel, CHI 2012): a speed-adaptive first-order low-pass.

Per channel, at a fixed sample rate ``fs`` (Te = 1/fs), following the paper's algorithm:

    alpha(fc)  = 1 / (1 + tau / Te),  tau = 1 / (2 pi fc)
    dx[k]      = (x[k] - xh[k-1]) * fs                     (derivative, N/s)
    dxh[k]     = dxh[k-1] + alpha(d_cutoff) * (dx[k] - dxh[k-1])
    fc[k]      = min_cutoff + beta * |dxh[k]|
    xh[k]      = xh[k-1] + alpha(fc[k]) * (x[k] - xh[k-1])

with xh[0] = x[0], dxh[0] = 0 (the derivative uses the previous *filtered* value, as in the
paper's pseudo-code; some later implementations use the previous raw value). At rest the filter
is a first-order low-pass at about ``min_cutoff`` (DC group delay (1 - a) / a samples,
a = alpha(min_cutoff): 7.96 samples = 159 ms at 50 Hz and 1 Hz), and sensor noise raises the
cut-off a little through ``beta * |dxh|``; when the force moves, the cut-off rises and the lag
collapses. Units: forces in N, so ``beta`` is in Hz per (N/s).

Defaults (min_cutoff 1 Hz, beta 1 Hz/(N/s), d_cutoff 1 Hz) were tuned with ``characterise`` for
the load cells (noise 0.05 N sd; movements ~10 N/s): at 50 Hz the rest jitter equals the
window-9 moving average's (0.017 N) while the lag during movement drops from 80 ms to ~10 ms.
The same defaults work at 1 kHz (table in docs/signal.md).
"""

from __future__ import annotations

import math

import numpy as np

from ._base import SignalError, as_batch, as_sample

#: Defaults at the study's 50 Hz (see docs/signal.md for how they were chosen).
DEFAULT_MIN_CUTOFF = 1.0
DEFAULT_BETA = 1.0
DEFAULT_D_CUTOFF = 1.0


def smoothing_factor(cutoff_hz, fs: float):
    """alpha = 1 / (1 + fs / (2 pi fc)): the exponential-smoothing factor of a cut-off (Hz)."""
    return 1.0 / (1.0 + fs / (2.0 * math.pi * cutoff_hz))


class OneEuro:
    """One Euro filter on c channels at fixed sample rate ``fs`` (Hz).

    Parameters: ``min_cutoff`` (Hz, cut-off at rest: lower = less jitter, more lag),
    ``beta`` (Hz per N/s, speed coefficient: higher = less lag when moving),
    ``d_cutoff`` (Hz, cut-off of the derivative estimate).
    """

    def __init__(
        self,
        fs: float,
        min_cutoff: float = DEFAULT_MIN_CUTOFF,
        beta: float = DEFAULT_BETA,
        d_cutoff: float = DEFAULT_D_CUTOFF,
    ):
        for name, v in (("fs", fs), ("min_cutoff", min_cutoff), ("d_cutoff", d_cutoff)):
            if not (v > 0 and math.isfinite(v)):
                raise SignalError(f"OneEuro: {name}={v!r} must be a positive finite number (Hz)")
        if not (beta >= 0 and math.isfinite(beta)):
            raise SignalError(f"OneEuro: beta={beta!r} must be >= 0 (Hz per N/s)")
        self.fs = float(fs)
        self.min_cutoff = float(min_cutoff)
        self.beta = float(beta)
        self.d_cutoff = float(d_cutoff)
        self._a_d = smoothing_factor(self.d_cutoff, self.fs)
        self._c: int | None = None
        self.reset()

    def params(self) -> dict:
        """JSON-serialisable parameters."""
        return {"type": "one_euro", "fs": self.fs, "min_cutoff": self.min_cutoff,
                "beta": self.beta, "d_cutoff": self.d_cutoff}

    def rest_delay_samples(self) -> float:
        """Group delay at DC of the rest low-pass (beta = 0): (1 - a) / a samples."""
        a = smoothing_factor(self.min_cutoff, self.fs)
        return (1.0 - a) / a

    def reset(self) -> None:
        """Forget the state; the next sample initialises the filter."""
        self._c = None
        self._started = False

    def _alloc(self, c: int) -> None:
        self._c = c
        # state as lists of Python floats: on c = 8 channels the per-channel float loop is
        # ~2x cheaper than 13 NumPy calls on (8,) arrays, and the same IEEE operations
        self._xh = [0.0] * c
        self._dxh = [0.0] * c

    @property
    def cutoff(self) -> np.ndarray | None:
        """Current per-channel cut-off (Hz), None before the first sample."""
        if not self._started:
            return None
        return self.min_cutoff + self.beta * np.abs(np.array(self._dxh))

    def _core(self, x: list) -> None:
        """One sample (list of c floats) into the state, per channel (module docstring)."""
        if not self._started:
            self._xh = list(x)
            self._dxh = [0.0] * len(x)
            self._started = True
            return
        fs, a_d, beta, mc, two_pi = self.fs, self._a_d, self.beta, self.min_cutoff, 2.0 * math.pi
        xh, dxh = [], []
        for xi, h, dh in zip(x, self._xh, self._dxh):
            d = xi - h
            dh += (d * fs - dh) * a_d                 # dxh, from dx = (x - xh) fs
            a = (abs(dh) * beta + mc) * two_pi         # 2 pi fc
            xh.append(h + d * (a / (a + fs)))          # alpha = 2 pi fc / (2 pi fc + fs)
            dxh.append(dh)
        self._xh, self._dxh = xh, dxh

    def step(self, sample, out: np.ndarray | None = None) -> np.ndarray:
        """Filter one sample (c,) -> (c,)."""
        x = as_sample(sample, self._c, "OneEuro.step")
        if self._c is None:
            self._alloc(x.shape[0])
        self._core(x.tolist())
        if out is None:
            return np.array(self._xh)
        out[:] = self._xh
        return out

    def batch(self, samples) -> np.ndarray:
        """Filter (n, c) -> (n, c) from the current state; bit-identical to stepping."""
        X = as_batch(samples, self._c, "OneEuro.batch")
        if self._c is None:
            self._alloc(X.shape[1])
        Y = np.empty_like(X)
        for k, x in enumerate(X.tolist()):
            self._core(x)
            Y[k] = self._xh
        return Y

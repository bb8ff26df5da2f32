"""Static-sample removal of section V-B: drop samples of P slower than 0.005 m/s.

speed[k] = || dP/dt [k] || over the four components of P (m/s), with dP/dt from central
differences (``numpy.gradient``; one-sided at the ends). Offline only (central differences look
one sample ahead); the paper does not say which derivative it used.
"""

from __future__ import annotations

import numpy as np

from ._base import SignalError, as_batch


def speed(P, fs: float) -> np.ndarray:
    """Resultant speed (n,) in m/s of a point trajectory P (n, k) in m sampled at fs Hz."""
    P = as_batch(P, None, "speed")
    if P.shape[0] < 2:
        raise SignalError(f"speed: need at least 2 samples, got {P.shape[0]}")
    if not fs > 0:
        raise SignalError(f"speed: fs={fs!r} must be positive (Hz)")
    return np.linalg.norm(np.gradient(P, 1.0 / fs, axis=0), axis=1)


def static_mask(P, fs: float, threshold: float = 0.005) -> np.ndarray:
    """True where the sample is static (speed < threshold m/s); the paper removes these."""
    return speed(P, fs) < threshold

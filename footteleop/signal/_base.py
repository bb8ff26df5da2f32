"""Shared pieces of the signal stages: the error class and shape checks.

Every stage follows one protocol: ``step(sample, out=None) -> (c,)`` processes one sample
(streaming), ``batch(samples (n, c)) -> (n, c)`` processes many and gives the same numbers as
stepping them one by one from the same state (and leaves the same state behind), ``reset()``
returns to the freshly-constructed state. Buffers are allocated once, at the first sample, so
``step`` does no allocation except the returned copy (pass ``out=`` to avoid even that).
"""

from __future__ import annotations

import numpy as np

from ..errors import SignalError  # noqa: F401  (re-exported)


def as_sample(sample, channels: int | None, where: str) -> np.ndarray:
    """``sample`` as a 1-D float array, checked against the expected channel count."""
    x = np.asarray(sample, dtype=float)
    if x.ndim != 1 or (channels is not None and x.shape[0] != channels):
        want = f"({channels},)" if channels is not None else "(c,)"
        raise SignalError(f"{where}: sample of shape {x.shape}, expected {want}; pass one row")
    return x


def as_batch(samples, channels: int | None, where: str) -> np.ndarray:
    """``samples`` as a 2-D float array (n, c), checked against the expected channel count."""
    X = np.asarray(samples, dtype=float)
    if X.ndim != 2 or (channels is not None and X.shape[1] != channels):
        want = f"(n, {channels})" if channels is not None else "(n, c)"
        raise SignalError(f"{where}: batch of shape {X.shape}, expected {want}")
    return X

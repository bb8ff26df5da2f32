"""Foot command from the mapping output: axis selection, deadband, clip to [-1, 1].

For RCM coordinate j driven by foot DOF ``src[j]`` with zero band ``[lo_j, hi_j]`` (normalised
units, ``-1 < lo_j <= 0 <= hi_j < 1``), the mapping output ``m = D[src[j]]`` becomes

    u_j = clip( max(m - hi_j, 0) / (1 - hi_j) + min(m - lo_j, 0) / (1 + lo_j),  -1, 1 )

Inside the band u = 0 (the paper's zero band, section VI: the DOF counts as zero); outside, the
rest of the range is stretched linearly so that the workspace boundary m = +-1 still gives
u = +-1. u is a continuous, piecewise-linear function of m, which the no-jump argument of
docs/teleop.md relies on. Beyond the boundary (isometric push) u stays at +-1: the excess force
drives the rate part instead.
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError


class Deadband:
    """``step(m (4,)) -> u (4,)`` in coordinate order; ``batch(m (n, 4)) -> (n, 4)``.

    source: (4,) foot DOF index per coordinate. bands: (4, 2) ``[lo, hi]`` per coordinate.
    The returned array of ``step`` is an internal buffer, overwritten on the next call.
    """

    def __init__(self, source, bands):
        self.source = np.asarray(source, dtype=np.intp)
        b = np.asarray(bands, dtype=float)
        if b.shape != (len(self.source), 2):
            raise ConfigError(f"deadband: bands of shape {b.shape}, expected ({len(self.source)}, 2)")
        if not (np.all(b[:, 0] <= 0) and np.all(b[:, 1] >= 0) and np.all(b[:, 0] > -1)
                and np.all(b[:, 1] < 1)):
            raise ConfigError(f"deadband: each band needs -1 < lo <= 0 <= hi < 1, got {b.tolist()}; "
                              "lower deadband_scale in robots/teleop.toml [command]")
        self.lo = b[:, 0].copy()
        self.hi = b[:, 1].copy()
        self._inv_hi = 1.0 / (1.0 - self.hi)
        self._inv_lo = 1.0 / (1.0 + self.lo)
        self._u = np.zeros(len(self.source))
        # (source, lo, hi, 1/(1 - hi), 1/(1 + lo)) per coordinate for the float path
        self._consts = list(zip(self.source.tolist(), self.lo.tolist(), self.hi.tolist(),
                                self._inv_hi.tolist(), self._inv_lo.tolist()))

    @classmethod
    def from_config(cls, axes, zero_band=None, scale: float = 1.0) -> "Deadband":
        """Bands from :class:`AxisConfig` entries: a fixed fraction ``d`` gives ``[-d, d]``;
        ``None`` takes ``scale x zero_band[source]`` (the subject model's (4, 2) band, in
        D = (x, y, phi, theta) order), or no deadband when no model band is given."""
        zb = None if zero_band is None else np.asarray(zero_band, dtype=float)
        if zb is not None and zb.shape != (4, 2):
            raise ConfigError(f"deadband: subject model zero_band of shape {zb.shape}, expected (4, 2)")
        bands = []
        for a in axes:
            if a.deadband is not None:
                bands.append((-a.deadband, a.deadband))
            elif zb is not None:
                lo, hi = zb[a.source]
                bands.append((min(scale * lo, 0.0), max(scale * hi, 0.0)))
            else:
                bands.append((0.0, 0.0))
        return cls([a.source for a in axes], bands)

    def step(self, m) -> np.ndarray:
        """Foot command u (4,) for one mapping output m (4,) in D order."""
        m = m.tolist() if isinstance(m, np.ndarray) else [float(v) for v in m]
        self._u[:] = self.step_floats(m)
        return self._u

    def step_floats(self, m: list) -> list:
        """:meth:`step` on a list of floats (the pipeline's path: 4 numbers are cheaper as
        Python floats than as NumPy calls); NaN passes through as in the array form."""
        out = []
        for src, lo, hi, inv_hi, inv_lo in self._consts:
            x = m[src]
            a = x - hi
            a = (0.0 if a < 0.0 else a) * inv_hi
            u = x - lo
            u = (0.0 if u > 0.0 else u) * inv_lo + a
            u = 1.0 if u > 1.0 else u
            out.append(-1.0 if u < -1.0 else u)
        return out

    def batch(self, m) -> np.ndarray:
        """(n, 4) foot commands; the same numbers as :meth:`step` row by row."""
        m = np.asarray(m, dtype=float)
        x = m[:, self.source]
        u = (np.maximum(x - self.hi, 0.0) * self._inv_hi + np.minimum(x - self.lo, 0.0) * self._inv_lo)
        return np.maximum(np.minimum(u, 1.0), -1.0)

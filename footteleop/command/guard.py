"""Sample guard: a reading that is not eight finite forces within the load cells' range never
reaches the arm. It is counted under its reason (``shape``, ``nan``, ``range``, ``time``) and
the caller holds the arm on the last good state.

This is the first thing the pipeline does with a sample, before tare, filters, mapping or the
device model see it: a NaN that entered a filter would poison its state for the window's length.
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np

REASONS = ("shape", "nan", "range", "time")


class SampleGuard:
    """Accept (8,) force samples in ``[force_min, force_max]`` N with strictly increasing time.

    ``step(forces, t) -> str | None``: None when accepted, else the fault's reason (counted in
    :attr:`faults`). ``batch(forces (n, 8), t (n,)) -> (n,) bool accepted``, same counts.
    """

    def __init__(self, force_min: float = -20.0, force_max: float = 120.0, channels: int = 8):
        self.force_min = float(force_min)
        self.force_max = float(force_max)
        self.channels = channels
        self.faults: Counter = Counter()
        self.accepted = 0
        self._t_last = -math.inf

    def reset(self) -> None:
        self.faults.clear()
        self.accepted = 0
        self._t_last = -math.inf

    def check(self, forces, t: float) -> str | None:
        """The reason ``forces`` at time ``t`` (s) is rejected, or None; does not count."""
        f = forces
        if not isinstance(f, np.ndarray):
            try:
                f = np.asarray(f, dtype=float)
            except (TypeError, ValueError):
                return "shape"
        if f.shape != (self.channels,) or f.dtype.kind not in "fiu":
            return "shape"
        # builtin min/max on a list (NumPy reductions on 8 numbers cost ~0.7 us each); they do
        # not propagate NaN, so finiteness is tested first: the sum is finite unless an entry
        # is NaN/inf (or, for huge finite values, it overflows: then test one by one)
        x = f.tolist()
        if not math.isfinite(sum(x)) and not all(map(math.isfinite, x)):
            return "nan"
        lo = min(x)
        hi = max(x)
        if lo < self.force_min or hi > self.force_max:
            return "range"
        if not (math.isfinite(t) and t > self._t_last):
            return "time"
        return None

    def step(self, forces, t: float) -> str | None:
        """Check and count one sample; None when accepted."""
        reason = self.check(forces, t)
        if reason is None:
            self.accepted += 1
            self._t_last = t
        else:
            self.faults[reason] += 1
        return reason

    def batch(self, forces, t) -> np.ndarray:
        """Boolean mask of accepted rows; identical to calling :meth:`step` row by row."""
        t = np.asarray(t, dtype=float)
        ok = np.zeros(len(t), dtype=bool)
        for k in range(len(t)):
            ok[k] = self.step(forces[k], float(t[k])) is None
        return ok

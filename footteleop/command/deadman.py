"""Deadman: a foot off the pedal holds the arm.

With the foot off, nothing loads the springs beyond their pretension: every load cell reads its
home value f0_i (device.home_forces, section IV of the paper, 5.6 N on f1..f6). The deadman
trips when

    max_i |f_i - f0_i| < tolerance      for longer than hold  (s)

and releases (foot back on) as soon as ``max_i |f_i - f0_i| > release`` (>= tolerance: the gap
is a hysteresis band, so noise at the threshold does not chatter). The raw forces are used, not
the filtered ones: the filter's lag would delay the release.
"""

from __future__ import annotations

import math
import operator

import numpy as np


class Deadman:
    """``step(forces (8,), t) -> bool`` foot on the pedal; ``batch(forces, t) -> (n,) bool``.

    home: (8,) N pretension at home. tolerance, release: N. hold: s. Starts with the foot on
    (the first samples decide); :attr:`trips` counts on -> off transitions.
    """

    def __init__(self, home, tolerance: float = 0.25, hold: float = 0.30, release: float = 0.40):
        self.home = np.asarray(home, dtype=float).copy()
        self.tolerance = float(tolerance)
        self.release = float(release)
        self.hold = float(hold)
        self._home_l = self.home.tolist()
        self.reset()

    def set_home(self, home) -> None:
        """A new rest pretension f0 (8,) N (after a tare). Use this, not ``home[:] = ...``:
        ``step`` compares against a float copy of it."""
        self.home[:] = np.asarray(home, dtype=float)
        self._home_l = self.home.tolist()

    def reset(self) -> None:
        self.foot_on = True
        self.trips = 0
        self._quiet_since: float | None = None

    def step(self, forces, t: float) -> bool:
        # max |f_i - f0_i| on floats (8 numbers: cheaper than NumPy calls and a reduction);
        # builtin max skips a NaN that is not first, so a non-finite sum gives NaN as np.max
        f = forces.tolist() if isinstance(forces, np.ndarray) else [float(v) for v in forces]
        d = list(map(abs, map(operator.sub, f, self._home_l)))
        dev = max(d) if math.isfinite(sum(d)) else math.nan
        if dev > self.release:
            self.foot_on = True
            self._quiet_since = None
        elif dev < self.tolerance:
            if self._quiet_since is None:
                self._quiet_since = t
            if self.foot_on and t - self._quiet_since > self.hold:
                self.foot_on = False
                self.trips += 1
        else:
            self._quiet_since = None   # in the hysteresis band: neither quiet nor clearly on
        return self.foot_on

    def batch(self, forces, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        out = np.zeros(len(t), dtype=bool)
        for k in range(len(t)):
            out[k] = self.step(forces[k], float(t[k]))
        return out

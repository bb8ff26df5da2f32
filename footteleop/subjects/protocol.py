"""The paper's protocol (section V-A) as a sample-accurate schedule.

Three blocks, recorded at 50 Hz (section V-B):

* ``single1``: F, B, L, R, TU, TD, LT, RT, three trials each, in this order (24 movements);
* a 30 s break (foot lifted off the pedal: not recorded, a gap in ``t``);
* ``single2``: the same 24 movements again;
* a break, then ``diagonal``: the 12 diagonals of ``footteleop.directions.DIAGONAL`` x 3.

A movement is centre-out to the workspace boundary, a 1 s hold, and the return home, followed by
a short rest at home. Each block starts with ``initial_rest`` s (>= 1 s) at rest: the block's
home. Samples of a movement carry its code from the start of the outward phase to the end of the
return; rest samples carry ``home``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..directions import block_codes, BLOCKS

TRIALS_PER_DIRECTION = 3
BREAK_S = 30.0


@dataclass(frozen=True)
class Movement:
    """One centre-out-and-back movement; times in s from the block start."""

    block: str
    code: str
    trial: int
    start: float   # onset of the outward phase
    t_out: float   # outward duration
    hold: float    # hold at the boundary
    t_back: float  # return duration

    @property
    def end(self) -> float:
        return self.start + self.t_out + self.hold + self.t_back


def block_movements(block: str) -> list[tuple[str, int]]:
    """(code, trial) in protocol order for one block."""
    return [(c, j) for c in block_codes(block) for j in range(1, TRIALS_PER_DIRECTION + 1)]


def min_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk position profile s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5, tau clipped to [0, 1]."""
    tau = np.clip(tau, 0.0, 1.0)
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


__all__ = ["Movement", "block_movements", "min_jerk", "BLOCKS", "BREAK_S",
           "TRIALS_PER_DIRECTION"]

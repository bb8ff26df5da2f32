"""Calibration protocols: which labelled samples a mapping may be fitted on.

* ``v1`` (the paper's, section V-A): the single-direction block ``single1`` (F, B, L, R, TU,
  TD, LT, RT x 3 trials), data set 1.
* ``v2`` (ours): ``single1`` plus three trials of four of the twelve diagonals,
  ``V2_DIAGONALS = (RF, LB, LTU, FTD)``, chosen before any test so that every sign of every
  combined DOF appears once (x+ RF, x- LB/LTU, y+ RF/FTD, y- LB, theta+ LTU, theta- FTD) and
  every combination plane is present (x-y, x-theta, y-theta). The other eight diagonals
  (``HELD_OUT_DIAGONALS``: LF, RB, RTU, LTD, RTD, FTU, BTU, BTD) are never fitted on: set 3
  of a v2 model is scored on them only.

For the virtual subjects the v2 diagonal trials are taken from data set 3 (the ``diagonal``
block): its initial rest (the block's home), the movements of the four codes and the rests that
follow them; the held-out movements and the rests after them are dropped. A live v2 session
(``footteleop calibrate --protocol v2``) records the same 24 + 12 movements in one sitting,
the diagonal trials labelled block ``diagonal``.
"""

from __future__ import annotations

import numpy as np

from ..directions import DIAGONAL, HOME
from ..errors import ModelError

PROTOCOLS = ("v1", "v2")
V2_DIAGONALS = ("RF", "LB", "LTU", "FTD")
HELD_OUT_DIAGONALS = tuple(c for c in DIAGONAL if c not in V2_DIAGONALS)


def check_protocol(protocol: str) -> str:
    if protocol not in PROTOCOLS:
        raise ModelError(f"unknown calibration protocol {protocol!r}: use one of {', '.join(PROTOCOLS)}")
    return protocol


def diagonal_codes(protocol: str) -> tuple[str, ...]:
    """The diagonals a protocol calibrates on (v1: none)."""
    return V2_DIAGONALS if check_protocol(protocol) == "v2" else ()


def calibration_rows(target: np.ndarray, codes) -> np.ndarray:
    """Rows of a diagonal block that belong to the calibration: the initial rest, the movements
    of ``codes`` and the rests that follow them (bool (n,))."""
    codes = set(codes)
    use = np.zeros(len(target), bool)
    last = None
    for i, c in enumerate(target):
        if c != HOME:
            last = c
        use[i] = (c in codes) or (c == HOME and (last is None or last in codes))
    return use


def calibration_data(rec, protocol: str = "v1"):
    """The calibration part of a labelled recording under ``protocol``.

    A recording with a ``single1`` block gives its ``single1`` rows, plus (v2) the calibration
    rows of its ``diagonal`` block; a recording without block labels is taken whole."""
    codes = diagonal_codes(protocol)
    blocks = set(rec.block)
    if "single1" not in blocks:
        return rec
    keep = rec.block == "single1"
    if codes and "diagonal" in blocks:
        d = rec.block == "diagonal"
        rows = np.zeros(len(rec), bool)
        rows[d] = calibration_rows(rec.target[d], codes)
        keep |= rows
    return rec.subset(keep)


def block_runs(block: np.ndarray) -> list[slice]:
    """Contiguous runs of equal block labels, as slices (moving averages and tares never span
    two blocks)."""
    out, start = [], 0
    for i in range(1, len(block) + 1):
        if i == len(block) or block[i] != block[start]:
            out.append(slice(start, i))
            start = i
    return out

"""Direction identification accuracy of section VI, and the zero band.

Input: normalised DOFs D (n, 4) = (x, y, phi, theta), ~[-1, 1], and the commanded direction code
of every sample. The zero band (4, 2) holds, per DOF, [lo, hi]; a value with lo <= v <= hi
counts as zero (section VI: 30 % of max/min for x, y, 40 % for phi, theta, from the modelling
data).

Rule (section VI), per sample with target code c:

* **single directions**: the sample *moves* if any of the four DOFs is non-zero; it is
  *correct* if sign(D) == intent(c) on all four (F: x = 0, y > 0, phi = 0, theta = 0).
* **diagonals**: the data are rotated by +45 deg (anti-clockwise) in the plane of the two DOFs
  the diagonal combines, which turns the target into a single axis; phi is ignored (neither in
  "correct" nor in "moves"). For x-y diagonals this is the paper's rule: LF -> -x', and
  correct = x' < 0, y' = 0, theta = 0. *Decision* for the x-theta and y-theta diagonals, which
  the paper does not spell out: "regarded as rotated single directions ... in a transformed
  coordinate" is applied the same way in the (x, theta) or (y, theta) plane, with
  a' = (a - b)/sqrt 2, b' = (a + b)/sqrt 2 for the plane (a, b) in DOF order: LTU -> -x',
  RTU -> +theta', FTU -> +theta', BTU -> -y'. ``rule="quadrant"`` instead skips the rotation and
  asks sign(D) == intent(c) on x, y, theta (LTU: x < 0, theta > 0, y = 0).
* samples at ``home`` are excluded.

Accuracy = (number of correct samples) / (number of moving samples), pooled over all samples
given (the paper's "sum ... over all the directions"); NaN when nothing moves.

Zero band and rotation: with ``band=None``, D must already be zero-banded (exact zeros, e.g.
from ``apply_zero_band``) and the rotated coordinate is zero only if |a| == |b| exactly, so
x-y diagonal samples are almost never "correct". With ``band=`` given, D is the raw mapping
output and the band is applied *after* the rotation (the rotated axes get the mean of the two
DOFs' bands, lo' = (lo_a + lo_b)/2, hi' = (hi_a + hi_b)/2); for single directions this is the
same as banding first. The paper's diagonal accuracies (57-72 %) are only reachable the second
way; it is the recommended call for diagonal blocks.
"""

from __future__ import annotations

import numpy as np

from ..directions import DIAGONAL, HOME, SINGLE, intent, is_valid_code
from ._base import MetricError

_R = 1.0 / np.sqrt(2.0)
RULES = ("rotate", "quadrant")


def _band(band) -> np.ndarray:
    B = np.asarray(band, dtype=float)
    if B.shape != (4, 2) or not np.all(B[:, 0] <= B[:, 1]) or not np.all(np.isfinite(B)):
        raise MetricError(f"zero band of shape {B.shape}: expected (4, 2) finite rows [lo, hi], lo <= hi")
    return B


def apply_zero_band(D, band) -> np.ndarray:
    """Copy of D (n, 4) with every value inside its DOF's [lo, hi] (inclusive) set to 0."""
    D = np.asarray(D, dtype=float)
    if D.shape[-1:] != (4,):
        raise MetricError(f"apply_zero_band: D of shape {D.shape}, expected (n, 4)")
    B = _band(band)
    out = D.copy()
    out[(D >= B[:, 0]) & (D <= B[:, 1])] = 0.0
    return out


def _plane(code: str) -> tuple[int, int]:
    i, j = np.nonzero(intent(code))[0]
    return int(i), int(j)


def _evaluate(D: np.ndarray, code: str, band, rule: str):
    """(correct, moving) bool arrays for samples D (m, 4) all of target ``code``."""
    g = intent(code)
    E = D.copy()
    counted = np.ones(4, bool)
    Bd = None if band is None else band.copy()
    if code in DIAGONAL:
        counted[2] = False  # phi is not counted for diagonals
        if rule == "rotate":
            i, j = _plane(code)
            a, b = D[:, i], D[:, j]
            E[:, i], E[:, j] = (a - b) * _R, (a + b) * _R
            gi, gj = g[i], g[j]
            g[i], g[j] = (gi - gj) * _R, (gi + gj) * _R
            if Bd is not None:
                Bd[i] = Bd[j] = 0.5 * (band[i] + band[j])
    if Bd is not None:
        E[(E >= Bd[:, 0]) & (E <= Bd[:, 1])] = 0.0
    E, g = E[:, counted], np.sign(g[counted])
    moving = np.any(E != 0, axis=1)
    correct = np.all(np.sign(E) == g, axis=1)
    return correct, moving


def direction_flags(D, codes, band=None, rule: str = "rotate"):
    """Per-sample (correct (n,), moving (n,), counted (n,)) bool arrays; home samples are
    neither correct, moving nor counted. See the module doc for the rule."""
    D = np.asarray(D, dtype=float)
    codes = np.asarray(codes, dtype=object)
    if D.ndim != 2 or D.shape[1] != 4 or codes.shape != (D.shape[0],):
        raise MetricError(
            f"direction accuracy: D {D.shape} and codes {codes.shape}: expected (n, 4) and (n,)"
        )
    if rule not in RULES:
        raise MetricError(f"direction accuracy: rule {rule!r} unknown, use one of {RULES}")
    B = None if band is None else _band(band)
    correct = np.zeros(D.shape[0], bool)
    moving = np.zeros(D.shape[0], bool)
    for code in set(codes.tolist()):
        if not is_valid_code(code):
            raise MetricError(f"direction accuracy: unknown direction code {code!r} in codes")
        if code == HOME:
            continue
        sel = codes == code
        correct[sel], moving[sel] = _evaluate(D[sel], code, B, rule)
    return correct, moving, codes != HOME


def direction_accuracy(D, codes, band=None, rule: str = "rotate") -> float:
    """Correct samples / moving samples over all non-home samples (section VI); NaN if none move.

    D (n, 4) normalised DOFs, zero-banded already (``band=None``) or raw with ``band`` (4, 2);
    codes (n,) direction codes (``"home"`` samples excluded).
    """
    correct, moving, _ = direction_flags(D, codes, band, rule)
    n = int(moving.sum())
    return float(correct.sum() / n) if n else float("nan")


def direction_accuracy_by_code(D, codes, band=None, rule: str = "rotate") -> dict:
    """{code: accuracy} for every movement code present (protocol order), NaN if none move."""
    correct, moving, _ = direction_flags(D, codes, band, rule)
    codes = np.asarray(codes, dtype=object)
    present = set(codes.tolist()) - {HOME}
    out = {}
    for code in [c for c in SINGLE + DIAGONAL if c in present]:
        sel = codes == code
        n = int(moving[sel].sum())
        out[code] = float(correct[sel].sum() / n) if n else float("nan")
    return out

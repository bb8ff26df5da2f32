"""Direction codes of the paper's protocol (section V-A) and their intent sign vectors.

Foot DOFs D = (x, y, phi, theta), SI units (m, m, rad, rad). Sign conventions
(docs/architecture.md):

* x+ = right (R), x- = left (L)
* y+ = forward (F), y- = backward (B)
* phi+ = counter-clockwise seen from above = left torsion (LT), phi- = right torsion (RT)
* theta+ = toe up (TU), theta- = toe down (TD)

``intent(code)`` is the unnormalised sign vector of the commanded direction, e.g.
``intent("LF") == (-1, 1, 0, 0)`` and ``intent("LTU") == (-1, 0, 0, 1)``. The neutral posture
between movements is ``HOME`` (intent all zeros).
"""

from __future__ import annotations

import numpy as np

from .errors import DirectionError  # noqa: F401  (re-exported)

#: DOF order of every (.., 4) array in the project.
DOF_NAMES = ("x", "y", "phi", "theta")

#: Single directions in the order the paper's subjects performed them (section V-A).
SINGLE = ("F", "B", "L", "R", "TU", "TD", "LT", "RT")

#: Diagonal directions in the paper's order (section V-A): x-y, then x-theta, then y-theta.
DIAGONAL = ("LF", "RF", "LB", "RB", "LTU", "RTU", "LTD", "RTD", "FTU", "BTU", "FTD", "BTD")

#: Data sets of the study: 1 = first single block (calibration), 2 = second single block,
#: 3 = diagonal block.
BLOCKS = ("single1", "single2", "diagonal")

#: Label of the rest posture between movements.
HOME = "home"

#: Every valid code, HOME included.
ALL_CODES = SINGLE + DIAGONAL + (HOME,)


# Elementary codes -> (DOF index, sign). Diagonal codes are concatenations of two of them.
_ELEMENTS = {
    "R": (0, 1.0),
    "L": (0, -1.0),
    "F": (1, 1.0),
    "B": (1, -1.0),
    "LT": (2, 1.0),
    "RT": (2, -1.0),
    "TU": (3, 1.0),
    "TD": (3, -1.0),
}

# Diagonals split into their two elements (the first letter is always L/R/F/B).
_DIAGONAL_PARTS = {code: (code[0], code[1:]) for code in DIAGONAL}


def _build_intents() -> dict[str, np.ndarray]:
    table: dict[str, np.ndarray] = {HOME: np.zeros(4)}
    for code in SINGLE:
        v = np.zeros(4)
        i, s = _ELEMENTS[code]
        v[i] = s
        table[code] = v
    for code, parts in _DIAGONAL_PARTS.items():
        v = np.zeros(4)
        for part in parts:
            i, s = _ELEMENTS[part]
            v[i] = s
        table[code] = v
    for v in table.values():
        v.flags.writeable = False
    return table


_INTENTS = _build_intents()

_CALIBRATION = {"x": ("L", "R"), "y": ("F", "B"), "phi": ("LT", "RT"), "theta": ("TU", "TD")}


def is_valid_code(code: object) -> bool:
    """True if ``code`` is one of SINGLE, DIAGONAL or HOME (case-sensitive)."""
    return isinstance(code, str) and code in _INTENTS


def intent(code: str) -> np.ndarray:
    """The sign vector (4,) of direction ``code`` in DOF order (x, y, phi, theta).

    Entries are -1, 0 or +1 (not normalised): ``intent("LF") -> [-1, 1, 0, 0]``,
    ``intent("TU") -> [0, 0, 0, 1]``, ``intent("home") -> [0, 0, 0, 0]``. Returns a fresh copy.
    """
    if not is_valid_code(code):
        raise DirectionError(
            f"unknown direction code {code!r}: use one of {', '.join(ALL_CODES)}"
        )
    return _INTENTS[code].copy()


def is_diagonal(code: str) -> bool:
    """True for the twelve diagonal codes (raises DirectionError for unknown codes)."""
    intent(code)
    return code in DIAGONAL


def calibration_codes(dof: str | int) -> tuple[str, str]:
    """The two single directions whose data fit a DOF's row of T (section VI, eq. ICA).

    x: (L, R); y: (F, B); phi: (LT, RT); theta: (TU, TD). ``dof`` is a name or an index 0..3.
    """
    if isinstance(dof, (int, np.integer)) and not isinstance(dof, bool):
        if not 0 <= dof < 4:
            raise DirectionError(f"DOF index {dof} out of range: use 0..3 for {DOF_NAMES}")
        dof = DOF_NAMES[int(dof)]
    if dof not in _CALIBRATION:
        raise DirectionError(f"unknown DOF {dof!r}: use one of {', '.join(DOF_NAMES)}")
    return _CALIBRATION[dof]


def block_codes(block: str) -> tuple[str, ...]:
    """The direction codes of a block in protocol order (each performed 3 times in a row)."""
    if block in ("single1", "single2"):
        return SINGLE
    if block == "diagonal":
        return DIAGONAL
    raise DirectionError(f"unknown block {block!r}: use one of {', '.join(BLOCKS)}")

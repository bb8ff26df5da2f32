"""The calibration session's cue plan: the paper's single-direction block (section V-A) and,
under protocol v2 (docs/mapping.md), three trials of four diagonals after it (RF, LB, LTU, FTD:
``footteleop.mapping.protocol.V2_DIAGONALS``), labelled block ``diagonal``.

Order and trial count come from :mod:`footteleop.subjects.protocol` (``block_movements``: F, B,
L, R, TU, TD, LT, RT, three trials each); nominal phase durations (initial rest, outward, 1 s
hold, return, rest) are the virtual subjects' defaults (``SubjectParams``), so a virtual subject
played by the emulator and a person following the cues move on the same plan. The plan is
nominal: the session is paced by the foot (see session.py), the times drive the cues only.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..directions import intent
from ..subjects.model import SubjectParams
from ..subjects.protocol import Movement, block_movements

#: what the terminal says for each code
DIRECTION_NAMES = {
    "F": "FORWARD", "B": "BACKWARD", "L": "LEFT", "R": "RIGHT", "TU": "TOE UP",
    "TD": "TOE DOWN", "LT": "LEFT TORSION (counter-clockwise)", "RT": "RIGHT TORSION (clockwise)",
    "RF": "RIGHT + FORWARD", "LB": "LEFT + BACKWARD", "LTU": "LEFT + TOE UP",
    "FTD": "FORWARD + TOE DOWN",
}


@dataclass(frozen=True)
class Timing:
    """Nominal phase durations, s (defaults: footteleop.subjects.SubjectParams)."""

    initial_rest: float
    t_out: float
    hold: float
    t_back: float
    rest: float

    @classmethod
    def protocol(cls) -> "Timing":
        p = SubjectParams()
        return cls(p.initial_rest, p.t_out, p.hold, p.t_back, p.rest)


def cue_plan(block: str = "single1", timing: Timing | None = None,
             protocol: str = "v1") -> list[Movement]:
    """The session's movements in order with nominal start times (s from session start):
    ``block``'s movements, then (protocol v2) the four calibration diagonals x 3 trials."""
    from ..mapping.protocol import diagonal_codes

    tm = timing or Timing.protocol()
    t = tm.initial_rest
    plan = []
    moves = [(block, c, j) for c, j in block_movements(block)]
    moves += [("diagonal", c, j) for c in diagonal_codes(protocol) for j in (1, 2, 3)]
    for blk, code, trial in moves:
        intent(code)        # validates the code
        mv = Movement(blk, code, trial, t, tm.t_out, tm.hold, tm.t_back)
        plan.append(mv)
        t = mv.end + tm.rest
    return plan


def plan_duration(plan: list[Movement], timing: Timing | None = None) -> float:
    """Nominal length of the session, s (last movement's end + a rest)."""
    tm = timing or Timing.protocol()
    return plan[-1].end + tm.rest if plan else 0.0

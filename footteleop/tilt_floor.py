"""The coupled tilt floor of the [rcm] box: a tilt lower limit that rises at shallow insertion.

robots/scene.toml [rcm] ``tilt_floor_shallow`` (deg) and ``tilt_floor_depth`` (m) define, with
the plain limits tilt >= tilt_lo and insertion >= ins_lo,

    floor(i) = tilt_lo + s max(0, i_c - i),    s = (tilt_shallow - tilt_lo) / (i_c - ins_lo)

(rad, i the insertion in m, i_c = ``tilt_floor_depth``, s in rad/m): floor(ins_lo) =
tilt_shallow, floor(i) = tilt_lo for i >= i_c, linear in between. The tilt lower limit of the
box becomes max(tilt_lo', floor(insertion)) (tilt_lo' = tilt_lo, or the command law's own
tighter limit). The floor is continuous in i (Lipschitz with constant s, a kink at i_c), so a
command clipped to it is continuous wherever the insertion is. Why: the near-vertical, shallow
corners of the box at large pan are out of the foot arm's reach (docs/teleop-ik.md, "Coupled
tilt floor"). Both keys absent: no floor (``TiltFloor`` None everywhere, the plain box).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TiltFloor:
    """floor(i) = tilt_lo + slope max(0, depth - i) (rad); tilt_lo rad, depth m, slope rad/m."""

    tilt_lo: float
    depth: float
    slope: float

    @classmethod
    def from_limits(cls, tilt_lo: float, ins_lo: float, shallow: float, depth: float) -> "TiltFloor":
        """The floor through (ins_lo, shallow) and (depth, tilt_lo); rad and m, depth > ins_lo."""
        t0, i0, d = float(tilt_lo), float(ins_lo), float(depth)
        return cls(t0, d, (float(shallow) - t0) / (d - i0))

    def at(self, insertion: float) -> float:
        """floor(insertion) (rad) for a float insertion (m)."""
        d = self.depth - insertion
        return self.tilt_lo + self.slope * d if d > 0.0 else self.tilt_lo

    def floor(self, insertion) -> np.ndarray:
        """floor(i) on an array of insertions (m) -> rad."""
        return self.tilt_lo + self.slope * np.maximum(0.0, self.depth - np.asarray(insertion, float))

    def project(self, R) -> tuple[np.ndarray, np.ndarray]:
        """(R', below): rows r = (pan, tilt, insertion, roll) of R (n, 4) with tilt raised onto
        the floor where it lies below it (what a command law clipping to the floor outputs), and
        the (n,) mask of the rows that moved."""
        R = np.array(R, float, ndmin=2)
        fl = self.floor(R[:, 2])
        below = R[:, 1] < fl
        R[below, 1] = fl[below]
        return R, below

    def as_dict(self) -> dict:
        return {"tilt_lo_deg": float(np.degrees(self.tilt_lo)), "depth_m": self.depth,
                "slope_deg_per_mm": float(np.degrees(self.slope)) * 1e-3}

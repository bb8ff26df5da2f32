"""Back-calculation anti-windup from the arm: the reference never leads the arm by more than a margin.

The command law's RCM limits are a box, but what the arm can reach (joints 5-7 at their limits
for large roll with pan/tilt) or how fast it can get there (the IK's slow-down near
singularities) depends on all four coordinates together (docs/teleop-ik.md). Without feedback
the command r* and Ruckig's state run on where the arm cannot follow (wind-up): the tip error
grows to tens of mm and, when the foot reverses, the reference first has to come back.

After each IK step, when the arm lags (tip error above ``tip_margin`` or roll error above
``roll_margin`` at the input q), the achieved coordinates r_a = pose_to_rcm(FK(q_new)) give
a band per coordinate (docs/teleop.md "What the arm cannot follow"):

    band_j = [r_a,j - m_j, r_a,j + m_j],
    m = (tip / (insertion sin(beta)), tip / insertion, tip, roll),   beta = beta0 + tilt

(the pan and tilt margins are the angles that move the tip by ``tip_margin``; roll does not
move the tip). Then

* the command law back-calculates its integrator (``HybridLaw.back_calculate``) so r* is in
  the band;
* Ruckig's state (position) is clamped into the band; a clamped coordinate keeps its velocity
  only if it points back into the band (else 0) and restarts with zero acceleration.

Inside the band nothing changes, so normal tracking (tip error ~ one cycle of target motion,
< 0.1 mm) is untouched. Config: robots/teleop.toml [windup] (``enabled``, ``tip_margin_mm``,
``roll_margin_deg``).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..config import load_toml
from ..paths import robot_file


class BackCalculation:
    """``step(res, q_new, u) -> bool``: clamp the command law and the smoother to the arm.

    ik: footteleop.ik.RcmIK (its model, tool frame and RCM frame). law: command.HybridLaw.
    smoother: trajectory.Smoother. tip_margin (m), roll_margin (rad). ``clamps`` counts the
    cycles that moved the reference.
    """

    def __init__(self, ik, law, smoother, tip_margin: float = 3e-4,
                 roll_margin: float = math.radians(10.0), enabled: bool = True):
        self.ik, self.law, self.smoother = ik, law, smoother
        self.tip_margin, self.roll_margin = float(tip_margin), float(roll_margin)
        self.enabled = bool(enabled)
        self.data = ik.model.createData()          # its own: the IK's data holds the input q
        self._ins_min = float(ik.params["min_insertion"])
        self.clamps = 0

    @classmethod
    def from_config(cls, ik, law, smoother, config="teleop.toml") -> "BackCalculation":
        from ..schemas import TELEOP

        t = load_toml(robot_file(str(config)), TELEOP).get("windup", {})
        return cls(ik, law, smoother, float(t.get("tip_margin_mm", 0.3)) * 1e-3,
                   math.radians(float(t.get("roll_margin_deg", 10.0))),
                   bool(t.get("enabled", True)))

    def achieved(self, q) -> np.ndarray:
        """r (4,) of the tool pose at q (the tip projected on the shaft line)."""
        pin.framesForwardKinematics(self.ik.model, self.data, q)
        return self.ik.rcm.from_pose(self.data.oMf[self.ik.frame])

    def band(self, r_a) -> tuple[np.ndarray, np.ndarray]:
        from .saturation import margin_band

        return margin_band(self.ik, self._ins_min, self.tip_margin, self.roll_margin, r_a)

    def step(self, res, q, u) -> bool:
        if not self.enabled or (res.tip_error <= self.tip_margin
                                and res.roll_error <= self.roll_margin):
            return False
        p, v, a = self.smoother.state
        r_a = self.achieved(q)
        r_a[3] = p[3] + math.remainder(r_a[3] - p[3], 2.0 * math.pi)   # roll next to the reference
        lo, hi = self.band(r_a)
        moved = self.law.back_calculate(u, lo, hi)
        over, under = p > hi, p < lo
        if over.any() or under.any():
            p = np.minimum(np.maximum(p, lo), hi)
            v[over] = np.minimum(v[over], 0.0)
            v[under] = np.maximum(v[under], 0.0)
            a[over | under] = 0.0
            self.smoother.reset(p, v, a)
            moved = True
        self.clamps += moved
        return moved

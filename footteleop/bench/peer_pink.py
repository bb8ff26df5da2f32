"""The peer: Pink's differential IK (``pink.solve_ik`` with the daqp QP solver).

One step of the peer solves, as in Pink (Caron et al., github.com/stephane-caron/pink)::

    min_dq  1/2 ||J dq - gain * e||_W^2 + damping/2 ||dq||^2
    s.t.    configuration limits (q + dq within [q_min, q_max], gain 0.5) and
            velocity limits (|dq| <= v_max dt)

with ``e`` the frame-pose error (SE(3) log, m and rad) of ``frame`` to the target, then integrates
``q <- q (+) dq``. It is timed with the same inputs (model, start q, targets, dt, limits) as our IK
so that the two numbers compare like for like; the bench also reports both tracking errors, so a
fast-but-wrong solver cannot win.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin


class PinkPeer:
    """Pink IK on one frame-pose task (+ a light posture task), configuration + velocity limits.

    ``velocity_limit`` (nv,) rad/s: None reads ``model.velocityLimit``.
    """

    def __init__(self, model, data, frame: str, dt: float, q0: np.ndarray,
                 solver: str = "daqp", posture_cost: float = 1e-3, damping: float = 1e-12,
                 velocity_limit=None):
        import pink
        from pink.limits import ConfigurationLimit, VelocityLimit

        self.pink = pink
        self.dt = float(dt)
        self.solver = solver
        self.damping = damping
        self.configuration = pink.Configuration(model, data, np.asarray(q0, float))
        self.frame_task = pink.FrameTask(frame, position_cost=1.0, orientation_cost=1.0)
        self.posture_task = pink.PostureTask(cost=posture_cost)
        self.posture_task.set_target(np.asarray(q0, float))
        self.tasks = [self.frame_task, self.posture_task]
        self.limits = [ConfigurationLimit(model), VelocityLimit(model, velocity_limit)]
        self.frame = frame

    def step(self, q: np.ndarray, target: pin.SE3) -> np.ndarray:
        """One IK step from q toward the SE(3) target; returns the next configuration."""
        cfg = self.configuration
        cfg.update(q)  # forward kinematics + joint Jacobians, as our IK does each step
        self.frame_task.set_target(target)
        v = self.pink.solve_ik(cfg, self.tasks, self.dt, solver=self.solver,
                               damping=self.damping, limits=self.limits, safety_break=False)
        return cfg.integrate(v, self.dt)

    def pose(self, q: np.ndarray) -> pin.SE3:
        self.configuration.update(q)
        return self.configuration.get_transform_frame_to_world(self.frame)

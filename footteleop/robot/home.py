"""Home configuration of an instrument arm: shaft through the trocar, tip at a set depth.

Solved once at load time by damped Gauss-Newton on a 5-D task (roll about the shaft is left free
and settles near the seed through the nullspace posture term):

    tip position      p(q) = c + s0 d0            (3 rows, m)
    shaft direction   z(q) = d0                   (2 rows: the x, y tool-frame components of d0)

with c the trocar, d0 the unit home direction (into the patient) and s0 the home insertion.
Because the tip lies on the line c + s d0 and the shaft is along d0, the shaft passes through c.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import RobotError


def solve_home(model: pin.Model, tool_frame: int, trocar: np.ndarray, direction: np.ndarray,
               insertion: float, q_seed: np.ndarray, name: str = "arm",
               tol: float = 1e-9, max_iter: int = 500) -> np.ndarray:
    """q (nq,) with the tool tip at ``trocar + insertion * direction`` and z along ``direction``.

    Raises RobotError if the pose is out of reach or would violate the joint limits.
    """
    data = model.createData()
    q = np.clip(np.asarray(q_seed, float).copy(), model.lowerPositionLimit, model.upperPositionLimit)
    target = trocar + insertion * direction
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    err = np.inf
    for _ in range(max_iter):
        pin.computeJointJacobians(model, data, q)  # also runs forward kinematics
        M = pin.updateFramePlacement(model, data, tool_frame)
        J = pin.getFrameJacobian(model, data, tool_frame, pin.LOCAL)
        R = M.rotation
        dl = R.T @ direction  # home direction in the tool frame; (0, 0, 1) when aligned
        # d(dl)/dt = dl x omega_local = [dl]x omega_local; keep the x, y rows
        Jd = np.array([[0.0, -dl[2], dl[1]], [dl[2], 0.0, -dl[0]]]) @ J[3:]
        A = np.vstack([J[:3], Jd])
        e = np.concatenate([R.T @ (target - M.translation), -dl[:2]])
        err = float(np.linalg.norm(e))
        if err < tol:
            break
        lam = 1e-6 + 1e-2 * err
        dq = A.T @ np.linalg.solve(A @ A.T + lam * np.eye(5), e)
        # nullspace pull toward the seed keeps the roll and the elbow where the seed put them
        z = 0.1 * (q_seed - q)
        dq += z - A.T @ np.linalg.solve(A @ A.T + lam * np.eye(5), A @ z)
        q = np.clip(q + dq, lo, hi)
    if err > 1e-6:
        raise RobotError(
            f"arm {name!r}: no home configuration puts the shaft through the trocar "
            f"(residual {err:.2e}); move base_xyz or the trocar in robots/scene.toml"
        )
    return q

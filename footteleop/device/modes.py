"""Elastic / isometric mode per DOF from the eight readings (paper sec. II-A, IV-B "Isometric").

A compression spring is bottomed when its reading reaches f_0 + k travel (within
bottom_tolerance); the pitch is at its stop when |M_x| reaches K_p theta_stop. In isometric mode
the pose no longer moves and the extra reading is the input for rate control:

    excess[:3] = sum_{i bottomed} lambda_i dL_i/dX,   lambda_i = f_ci - (f_0i + k_i travel) >= 0
    excess[3]  = M_x - sign(M_x) K_p theta_stop  (0 inside the stop)

i.e. the foot's wrench beyond what holds the MF at the boundary (N, N, N m, N m along +x, +y,
+phi, +theta). It is 0 in elastic mode and at the boundary and grows continuously.

Attribution of a bottomed spring to DOFs: n = sum_{i bottomed} dL_i/dX, scaled per DOF by the
workspace half-range and normalised; DOF j is isometric when |n_j| >= isometric_share. Pushing
right bottoms springs 4 and 6, whose normals add to pure +x (their yaw terms cancel), so only x is
isometric; a single bottomed lateral spring blocks both x and phi and flags both.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kinematics import length_jacobian
from .pitch import pitch_excess, pitch_stiffness, pitch_torque


@dataclass(frozen=True)
class ModeState:
    """Mode of each DOF (x, y, phi, theta). Arrays are (4,) (or (n, 4) from a batch call).

    pose: saturated pose (m, m, rad, rad); isometric: bool per DOF; excess: isometric excess
    wrench (N, N, N m, N m), signed along the DOF; bottomed: (6,) / (n, 6) springs at solid length.
    """

    pose: np.ndarray
    isometric: np.ndarray
    excess: np.ndarray
    bottomed: np.ndarray

    def __getitem__(self, i) -> "ModeState":
        """Row i of a batch result."""
        return ModeState(self.pose[i], self.isometric[i], self.excess[i], self.bottomed[i])

    def __len__(self) -> int:
        return 0 if self.pose.ndim == 1 else self.pose.shape[0]


def mode_state(cfg, forces: np.ndarray, poses: np.ndarray) -> ModeState:
    """Batch: forces (n, 8) readings, poses (n, 4) from pose_from_forces -> ModeState (n, ...)."""
    fb = cfg.pretension + cfg.k * cfg.travel
    fc = forces[:, :6]
    bottomed = fc >= fb - cfg.bottom_tolerance
    lam = np.where(bottomed, np.maximum(fc - fb, 0.0), 0.0)
    G = length_jacobian(cfg.base_points, cfg.mobile_points, poses[:, :3])  # (n, 6, 3)
    excess = np.zeros((forces.shape[0], 4))
    excess[:, :3] = np.einsum("ni,nij->nj", lam, G)
    excess[:, 3] = pitch_excess(forces[:, 6], forces[:, 7], cfg.levers, cfg.k_pitch, cfg.theta_stop)

    normal = np.einsum("ni,nij->nj", bottomed.astype(float), G) * cfg.workspace[:3]
    norm = np.linalg.norm(normal, axis=1, keepdims=True)
    share = np.divide(np.abs(normal), norm, out=np.zeros_like(normal), where=norm > 0)
    iso = np.zeros((forces.shape[0], 4), dtype=bool)
    iso[:, :3] = bottomed.any(axis=1, keepdims=True) & (share >= cfg.isometric_share)
    M = pitch_torque(forces[:, 6], forces[:, 7], cfg.levers)
    lim = pitch_stiffness(M, cfg.k_pitch) * cfg.theta_stop
    iso[:, 3] = np.abs(M) >= lim - cfg.bottom_tolerance * min(cfg.levers)
    return ModeState(pose=poses, isometric=iso, excess=excess, bottomed=bottomed)

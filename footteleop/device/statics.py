"""Statics of the spring network: structure matrix (eq. (11)), 4-DOF J_s, wrench, stiffness
(eq. (12)) and elastic energy. SI units; X = (x, y, phi), pose = (x, y, phi, theta).

Sign convention (documented in docs/device.md): J = (dL/dX)^T, column i = [e_i; det(R b_i, e_i)]
with e_i = (B_i - A_i)/L_i. W = J f_c is then the wrench the foot must exert on the MF to hold it
against spring readings f_c (the paper's W_e), equal to the gradient of the elastic energy, and
K = dW/dX = J C J^T + (dJ/dX) f_c is exactly eq. (12) (positive definite at home). The paper's
moment row det(u_i, R b_i) equals ours (u_i = -e_i); its force rows use u_i (the pull on the MF),
i.e. the opposite sign: the reaction felt by the foot. The paper writes J f with delta forces
f_i = f_ci - f_0i; the physical wrench uses the full reading (pretension included), which gives
the same value wherever J f_0 = 0 (at home in the symmetric layout) and the correct stiffness.
"""

from __future__ import annotations

import numpy as np

from .kinematics import guide_vectors, length_jacobian


def structure_matrix(base, mobile, X) -> np.ndarray:
    """J (..., 3, 6), eq. (11), in the sign convention above."""
    return np.swapaxes(length_jacobian(base, mobile, X), -1, -2)


def structure_matrix_4dof(base, mobile, levers, pose) -> np.ndarray:
    """J_s (..., 4, 8) = blockdiag(J, J_p), J_p = [b7, -b8], eq. (13)."""
    pose = np.asarray(pose, dtype=float)
    out = np.zeros(pose.shape[:-1] + (4, 8))
    out[..., :3, :6] = structure_matrix(base, mobile, pose[..., :3])
    out[..., 3, 6], out[..., 3, 7] = levers[0], -levers[1]
    return out


def length_hessians(base, mobile, X) -> np.ndarray:
    """d^2 L_i / dX^2, (..., 6, 3, 3): V^T (I - e e^T) V / L + diag(0, 0, -e.R b), V = [I | S R b]."""
    v, Rb = guide_vectors(base, mobile, X)
    L = np.hypot(v[..., 0], v[..., 1])
    e = v / L[..., None]
    V = np.zeros(v.shape[:-1] + (2, 3))
    V[..., 0, 0] = V[..., 1, 1] = 1.0
    V[..., 0, 2], V[..., 1, 2] = -Rb[..., 1], Rb[..., 0]
    P = np.eye(2) - e[..., :, None] * e[..., None, :]
    H = np.einsum("...ai,...ab,...bj->...ij", V, P, V) / L[..., None, None]
    H[..., 2, 2] -= np.einsum("...a,...a->...", e, Rb)
    return H


def planar_stiffness(base, mobile, k, X, fc) -> np.ndarray:
    """K (..., 3, 3) = J C J^T + (dJ/dX) f_c, eq. (12); fc (..., 6) readings (N)."""
    A = length_jacobian(base, mobile, X)
    K = np.einsum("...ia,i,...ib->...ab", A, np.asarray(k, dtype=float), A)
    return K + np.einsum("...i,...iab->...ab", fc, length_hessians(base, mobile, X))


def spring_energy(k, s0, travel, L, L0) -> np.ndarray:
    """Elastic energy of the compression springs (J), 0 at home; (..., 6) lengths -> (...).

    Spring i is compressed by s0 + (L_i - L_0i) from its free length (eq. (7)): energy
    k/2 (s0 + dL)^2 while 0 <= s0 + dL; slack (0) beyond free length; +inf past solid.
    """
    dL = np.asarray(L) - L0
    comp = np.maximum(s0 + dL, 0.0)
    e = 0.5 * np.asarray(k) * (comp**2 - s0**2)
    e = np.where(dL > travel + 1e-12, np.inf, e)
    return np.sum(e, axis=-1)


def pitch_energy(k_pitch, theta) -> np.ndarray:
    """K_p theta^2 / 2 (J), k7 for toe up, k8 for toe down."""
    theta = np.asarray(theta, dtype=float)
    return 0.5 * np.where(theta > 0, k_pitch[0], k_pitch[1]) * theta**2

"""An arm's capsule endpoints compiled (numba): ``ArmBodies.update`` without NumPy call overheads.

``ArmBodies._update_reference`` (footteleop/robot/collision.py) is the reference form:
Pinocchio's forward kinematics, the joints' placements as 4x4 arrays, one einsum for the
world endpoints, the motion bounds in NumPy. On a 7-joint arm with 10 capsules that is ~50 us
alone and ~110 us inside the three-arm loop (the rest of the cycle evicts it from the caches),
twice per cycle (the two hand arms move in the foot IK's collision world). This kernel does the
same in one call, for serial chains of 1-dof revolute joints about a frame axis (Pinocchio's
JointModelRX / RY / RZ: every arm of example-robot-data's catalog that the scene uses):

    liMi = jMi R_axis(q_i)             (Pinocchio's joint placement times the joint's rotation)
    oMi  = oMi[parent] liMi            (oMi[0] = identity, the universe)
    P_e  = R_{j(e)} L_e + p_{j(e)}     (every capsule's a, then every b; L: local endpoints, m)
    D = P_new - P,  V = D / dt (dt > 0),  m_k = max(|D_k|, |D_{k+K}|),  M_k += m_k

and returns max_k m_k (the arm's one bound increment). Other joint types keep the reference
form. tests/test_collision_kernel.py checks the two agree to 1e-12 m.
"""

from __future__ import annotations

import math

import numpy as np

try:  # numba is a dependency; the reference form keeps the world usable without it
    from numba import njit
except ImportError:  # pragma: no cover - only where numba is missing
    njit = None

#: Pinocchio joint type -> the kernel's axis code (rotation about x, y, z)
AXES = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}


def chain_tables(model):
    """(chain (nj, 2) int: parent, axis code; place (nj, 12): each joint placement's rotation
    row-major then translation), or None when a joint is not a revolute about a frame axis or
    its parent comes after it. Row 0 is the universe (identity)."""
    nj = model.njoints
    chain = np.zeros((nj, 3), np.int64)
    place = np.zeros((nj, 12))
    place[0, [0, 4, 8]] = 1.0
    for i in range(1, nj):
        code = AXES.get(model.joints[i].shortname())
        parent = int(model.parents[i])
        if code is None or parent >= i:
            return None
        M = model.jointPlacements[i]
        chain[i] = (parent, code, int(model.joints[i].idx_q))
        place[i, :9] = np.asarray(M.rotation, float).ravel()
        place[i, 9:] = np.asarray(M.translation, float)
    return chain, place


def _endpoints_core(q, chain, place, L, jidx, P, V, mc, inv_dt, Ro, po):
    """Forward kinematics of the chain at q (rad) into Ro (nj, 9) / po (nj, 3), the world
    endpoints P (2K, 3) moved there in place, V (2K, 3) = D inv_dt when inv_dt > 0, the bounds
    mc (K,) += m_k. Returns max_k m_k (m)."""
    nj = chain.shape[0]
    for a in range(9):
        Ro[0, a] = place[0, a]
    po[0, 0] = po[0, 1] = po[0, 2] = 0.0
    M = np.empty(9)
    for i in range(1, nj):
        par, ax = chain[i, 0], chain[i, 1]
        c, s = math.cos(q[chain[i, 2]]), math.sin(q[chain[i, 2]])
        for a in range(9):
            M[a] = place[i, a]
        # liMi's rotation: the placement's rotation times R_axis(q): mixes two of its columns
        u, w = (1, 2) if ax == 0 else (2, 0) if ax == 1 else (0, 1)
        for r in range(3):
            x, y = M[3 * r + u], M[3 * r + w]
            M[3 * r + u] = c * x + s * y
            M[3 * r + w] = c * y - s * x
        for r in range(3):
            for col in range(3):
                Ro[i, 3 * r + col] = (Ro[par, 3 * r] * M[col] + Ro[par, 3 * r + 1] * M[3 + col]
                                      + Ro[par, 3 * r + 2] * M[6 + col])
            po[i, r] = (Ro[par, 3 * r] * place[i, 9] + Ro[par, 3 * r + 1] * place[i, 10]
                        + Ro[par, 3 * r + 2] * place[i, 11] + po[par, r])
    n2 = L.shape[0]
    K = n2 // 2
    e = np.empty(n2)
    for k in range(n2):
        j = jidx[k]
        ss = 0.0
        for r in range(3):
            x = (Ro[j, 3 * r] * L[k, 0] + Ro[j, 3 * r + 1] * L[k, 1] + Ro[j, 3 * r + 2] * L[k, 2]
                 + po[j, r])
            d = x - P[k, r]
            if inv_dt > 0.0:
                V[k, r] = d * inv_dt
            P[k, r] = x
            ss += d * d
        e[k] = math.sqrt(ss)
    mmax = 0.0
    for k in range(K):
        m = e[k] if e[k] > e[k + K] else e[k + K]
        mc[k] += m
        if m > mmax:
            mmax = m
    return mmax


if njit is None:
    ENDPOINTS = None
else:
    ENDPOINTS = njit(cache=True)(_endpoints_core)

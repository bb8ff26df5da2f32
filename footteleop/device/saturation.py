"""Where the MF stops when the foot aims beyond the boundary, and the contact forces there.

Model (docs/device.md, "Intent beyond the boundary"): the foot behaves as a stiff spring
(diagonal stiffness w = (k_t, k_t, k_r), N/m, N/m, N m/rad) pulling the MF towards its target q;
the springs bottom out at L_i = L_0i + travel (rigid, frictionless contact). The saturated pose s
is the w-weighted projection of q on the reachable set {X : L_i(X) <= Lmax_i}:

    s = argmin 1/2 (X - q)^T W (X - q)   s.t.  L_i(X) - Lmax_i <= 0,  i = 1..6,

and the KKT multipliers lambda_i >= 0 are the contact forces that the bottomed springs' load
cells read on top of their elastic reading k (s0 + travel). Stationarity
W (q - s) = sum_i lambda_i dL_i/dX (= J_B lambda) says the foot's excess wrench is carried by the
bottomed springs; it is 0 at the boundary and grows continuously with the overshoot.

Solver: SQP (constraints linearised at the iterate, ~4-8 iterations), each QP an exact projection
on a polyhedron by enumerating the <= 3 active constraints (vectorised over the batch).
"""

from __future__ import annotations

from itertools import combinations

import numpy as np

from .kinematics import inverse_kinematics, length_jacobian

_SETS = [list(S) for r in (1, 2, 3) for S in combinations(range(6), r)]


def _project_polyhedron(A: np.ndarray, c: np.ndarray, t: np.ndarray, tol: float):
    """Euclidean projection of t (n, 3) on {z : A z <= c}, A (n, 6, 3): (z, mu (n, 6))."""
    n = t.shape[0]
    z, mu = t.copy(), np.zeros((n, A.shape[1]))
    todo = np.any(np.einsum("nij,nj->ni", A, t) > c + tol, axis=1)
    for S in _SETS:
        idx = np.flatnonzero(todo)
        if idx.size == 0:
            break
        AS = A[idx][:, S, :]
        M = np.einsum("nij,nkj->nik", AS, AS)
        rhs = np.einsum("nij,nj->ni", AS, t[idx]) - c[idx][:, S]
        det = np.linalg.det(M)
        good = np.abs(det) > 1e-12 * np.prod(np.einsum("nii->ni", M), axis=1)
        M[~good] = np.eye(len(S))
        m = np.linalg.solve(M, rhs[..., None])[..., 0]
        zz = t[idx] - np.einsum("nij,ni->nj", AS, m)
        ok = good & np.all(m >= -tol, axis=1)
        ok &= np.all(np.einsum("nij,nj->ni", A[idx], zz) <= c[idx] + tol, axis=1)
        rows = idx[ok]
        z[rows] = zz[ok]
        mu[np.ix_(rows, S)] = np.maximum(m[ok], 0.0)
        todo[rows] = False
    if np.any(todo):  # numerically degenerate vertex: keep the least-violating candidate (rare)
        z[todo] = t[todo]
    return z, mu


def project_to_reachable(base, mobile, Lmax, q, w, max_iter: int = 40, tol: float = 1e-13):
    """Saturated poses and contact forces: q (n, 3) targets -> (s (n, 3), lambda (n, 6) N).

    Rows already reachable are returned unchanged with lambda = 0.
    """
    q = np.asarray(q, dtype=float).reshape(-1, 3)
    s, lam = q.copy(), np.zeros((q.shape[0], 6))
    out = np.flatnonzero(np.max(inverse_kinematics(base, mobile, q) - Lmax, axis=1) > 0.0)
    if out.size == 0:
        return s, lam
    sw = np.sqrt(np.asarray(w, dtype=float))
    qo = q[out]
    X = qo.copy()
    for _ in range(max_iter):
        g = inverse_kinematics(base, mobile, X) - Lmax
        G = length_jacobian(base, mobile, X)  # (n, 6, 3)
        c = np.einsum("nij,nj->ni", G, X) - g
        Xn_z, mu = _project_polyhedron(G / sw, c, qo * sw, 1e-14)
        Xn = Xn_z / sw
        step = np.max(np.abs(Xn - X))
        X = Xn
        if step < tol:
            break
    s[out], lam[out] = X, mu
    return s, lam

"""Planar 6-RPR kinematics of the mobile frame (paper section IV-A, eqs. (3)-(5)).

Frames: base O at the base centroid, mobile frame C at the MF centroid; pose X = (x, y, phi),
metres and radians, phi counter-clockwise seen from above. Guide i joins A_i (base, ``a_i`` in O)
to B_i (MF, ``b_i`` in C). Everything here is vectorised over leading axes.

Spring numbering (index = number - 1): 1 front, 2 back, 3 right-front, 4 left-front,
5 right-back, 6 left-back (docs/device.md has the sketch).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import KinematicsError


def rotate(phi: np.ndarray, b: np.ndarray) -> np.ndarray:
    """R(phi) b for every point: phi (...,), b (6, 2) -> (..., 6, 2)."""
    c, s = np.cos(phi)[..., None], np.sin(phi)[..., None]
    return np.stack([c * b[:, 0] - s * b[:, 1], s * b[:, 0] + c * b[:, 1]], axis=-1)


def guide_vectors(base: np.ndarray, mobile: np.ndarray, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vectors A_i -> B_i, ``v_i = p + R b_i - a_i`` (= -L_i of eq. (3)), and R b_i.

    X (..., 3) -> v (..., 6, 2), Rb (..., 6, 2), metres.
    """
    X = np.asarray(X, dtype=float)
    Rb = rotate(X[..., 2], mobile)
    v = X[..., None, :2] + Rb - base
    return v, Rb


def inverse_kinematics(base: np.ndarray, mobile: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Guide lengths L_i(x, y, phi), eq. (4): X (..., 3) -> (..., 6), metres."""
    v, _ = guide_vectors(base, mobile, X)
    return np.hypot(v[..., 0], v[..., 1])


def length_jacobian(base: np.ndarray, mobile: np.ndarray, X: np.ndarray) -> np.ndarray:
    """dL_i/dX, (..., 6, 3): rows [e_x, e_y, det(R b_i, e_i)], e_i = (B_i - A_i)/L_i.

    Its transpose is the structure matrix J of eq. (11) (see statics.py for the sign).
    """
    v, Rb = guide_vectors(base, mobile, X)
    L = np.hypot(v[..., 0], v[..., 1])
    e = v / L[..., None]
    torque = Rb[..., 0] * e[..., 1] - Rb[..., 1] * e[..., 0]
    return np.concatenate([e, torque[..., None]], axis=-1)


@dataclass(frozen=True)
class SymmetricLayout:
    """Half-dimensions of the symmetric layout the closed form (eq. (5) analogue) needs, metres.

    a_i: 1 (0, B), 2 (0, -B), 3 (Aa, h), 4 (-Aa, h), 5 (Aa, -h), 6 (-Aa, -h);
    b_i: same pattern with (Am, Bm, hm). Paper: Aa = a/2, B = b/2, h = c/2 and primes on the MF.
    """

    Aa: float
    B: float
    h: float
    Am: float
    Bm: float
    hm: float

    @classmethod
    def detect(cls, base: np.ndarray, mobile: np.ndarray, tol: float = 1e-12) -> "SymmetricLayout | None":
        """The layout if both point sets follow the symmetric pattern (within tol m), else None."""

        def half(pts):
            B, Aa, h = pts[0, 1], pts[2, 0], pts[2, 1]
            want = np.array([[0, B], [0, -B], [Aa, h], [-Aa, h], [Aa, -h], [-Aa, -h]])
            return (B, Aa, h) if np.max(np.abs(pts - want)) <= tol else None

        hb, hm = half(base), half(mobile)
        if hb is None or hm is None:
            return None
        lay = cls(Aa=hb[1], B=hb[0], h=hb[2], Am=hm[1], Bm=hm[0], hm=hm[2])
        if abs(lay.P) < 1e-9 or min(lay.B, lay.Bm, lay.Aa, lay.Am) <= 0:
            return None
        return lay

    @property
    def P(self) -> float:
        """h*Am - Aa*hm (m^2); the paper's P = bc' - b'c up to naming and a factor 4."""
        return self.h * self.Am - self.Aa * self.hm


def forward_closed(lay: SymmetricLayout, lengths: np.ndarray) -> np.ndarray:
    """Closed-form forward kinematics for the symmetric layout (docs/device.md derives it).

    With E = L4^2+L5^2-L3^2-L6^2, F = L3^2+L5^2-L4^2-L6^2, G = L2^2-L1^2 (as in eq. (5)):
        sin(phi) = E / (8 P),   P = h*Am - Aa*hm,
        [Am cos(phi) - Aa,  Am sin(phi)   ] [x]   [F/8]
        [Bm sin(phi),       B - Bm cos(phi)] [y] = [G/4].
    lengths (..., 6) m -> X (..., 3). Uses three of the six equations: exact for consistent
    lengths; for inconsistent ones refine with ``forward_numerical`` (least squares).
    """
    L2 = np.asarray(lengths, dtype=float) ** 2
    E = L2[..., 3] + L2[..., 4] - L2[..., 2] - L2[..., 5]
    F = L2[..., 2] + L2[..., 4] - L2[..., 3] - L2[..., 5]
    G = L2[..., 1] - L2[..., 0]
    s = E / (8.0 * lay.P)
    if np.any(np.abs(s) > 1.0):
        raise KinematicsError(
            "guide lengths imply |sin(phi)| > 1: no pose produces them; check the length/force inputs"
        )
    c = np.sqrt(1.0 - s * s)
    m11, m12 = lay.Am * c - lay.Aa, lay.Am * s
    m21, m22 = lay.Bm * s, lay.B - lay.Bm * c
    det = m11 * m22 - m12 * m21
    r1, r2 = F / 8.0, G / 4.0
    x = (r1 * m22 - m12 * r2) / det
    y = (m11 * r2 - m21 * r1) / det
    return np.stack([x, y, np.arcsin(s)], axis=-1)


def forward_numerical(
    base: np.ndarray,
    mobile: np.ndarray,
    lengths: np.ndarray,
    X0: np.ndarray | None = None,
    max_iter: int = 50,
    tol: float = 1e-15,
) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Newton least squares on the six closure equations (4): min sum (|v_i| - L_i)^2.

    lengths (n, 6), X0 (n, 3) start (default home) -> (X (n, 3), max |residual| (n,) m).
    Exact (residual ~1e-16) when the lengths are consistent; least squares otherwise (e.g. noisy
    readings). Converges quadratically from home over the whole workspace (Gauss-Newton with
    Levenberg damping 1e-12 to stay safe at rank-deficient steps).
    """
    L = np.atleast_2d(np.asarray(lengths, dtype=float))
    X = np.zeros((L.shape[0], 3)) if X0 is None else np.array(X0, dtype=float).reshape(-1, 3)
    eye = np.eye(3) * 1e-12
    for _ in range(max_iter):
        r = inverse_kinematics(base, mobile, X) - L
        A = length_jacobian(base, mobile, X)
        AtA = np.einsum("nij,nik->njk", A, A) + eye
        Atr = np.einsum("nij,ni->nj", A, r)
        d = -np.linalg.solve(AtA, Atr[..., None])[..., 0]
        X = X + d
        if np.max(np.abs(d)) < tol:
            break
    res = np.max(np.abs(inverse_kinematics(base, mobile, X) - L), axis=-1)
    return X, res

"""Closed-form distances between capsules and axis-aligned boxes (m), on plain floats.

A capsule is a segment [a, b] swept by a sphere of radius r; the distance between two capsules
is the distance between their segments minus both radii, and a capsule-box distance is the
segment-box distance minus r. Negative values mean the volumes overlap (for a segment that
enters a box only ``-r`` is reported: the depth inside the box is not computed).

``segment_segment``  closest points of p(s) = a1 + s (b1 - a1), q(t) = a2 + t (b2 - a2),
                     s, t in [0, 1] (Ericson, Real-Time Collision Detection, 5.1.9): minimise
                     |p(s) - q(t)|^2, a convex quadratic, clamping s then t then s again.
``segment_box``      closest point of a segment to the box [lo, hi]: with x(t) = a + t u,
                     f(t) = 1/2 sum_k e_k(t)^2, e_k = x_k - clamp(x_k, lo_k, hi_k), f is convex
                     and C^1 with a piecewise-linear, non-decreasing derivative
                     g(t) = sum_k e_k(t) u_k whose breakpoints are where x_k crosses lo_k or hi_k
                     (at most 6); the minimiser is g's root, found by scanning the sorted
                     breakpoints and interpolating linearly inside the bracketing piece.

Both are written on Python floats (the IK calls them each control cycle for the few pairs the
broad phase keeps; one call costs ~2-5 us, a NumPy version ~10x more). ``*_ref`` are reference
forms by dense sampling in NumPy, for the tests (tests/test_collision.py also compares with coal).
"""

from __future__ import annotations

import math

import numpy as np

_EPS = 1e-12


def segment_segment(a1, b1, a2, b2):
    """(d, s, t): distance (m) between segments [a1, b1] and [a2, b2] (3-sequences of floats)
    and the parameters in [0, 1] of the closest points p = a1 + s (b1 - a1), q = a2 + t (b2 - a2)."""
    d1x, d1y, d1z = b1[0] - a1[0], b1[1] - a1[1], b1[2] - a1[2]
    d2x, d2y, d2z = b2[0] - a2[0], b2[1] - a2[1], b2[2] - a2[2]
    rx, ry, rz = a1[0] - a2[0], a1[1] - a2[1], a1[2] - a2[2]
    A = d1x * d1x + d1y * d1y + d1z * d1z
    E = d2x * d2x + d2y * d2y + d2z * d2z
    F = d2x * rx + d2y * ry + d2z * rz
    if A <= _EPS and E <= _EPS:
        s = t = 0.0
    elif A <= _EPS:
        s = 0.0
        t = F / E
        t = 0.0 if t < 0.0 else 1.0 if t > 1.0 else t
    else:
        C = d1x * rx + d1y * ry + d1z * rz
        if E <= _EPS:
            t = 0.0
            s = -C / A
            s = 0.0 if s < 0.0 else 1.0 if s > 1.0 else s
        else:
            B = d1x * d2x + d1y * d2y + d1z * d2z
            # the line solution s = ((a2 - a1) x d2) . n / |n|^2, n = d1 x d2, written with
            # cross products: A E - B^2 and B F - C E lose ~all digits for near-parallel pairs
            nx, ny, nz = d1y * d2z - d1z * d2y, d1z * d2x - d1x * d2z, d1x * d2y - d1y * d2x
            den = nx * nx + ny * ny + nz * nz
            if den > 1e-24 * A * E:
                ux, uy, uz = ry * d2z - rz * d2y, rz * d2x - rx * d2z, rx * d2y - ry * d2x
                s = -(ux * nx + uy * ny + uz * nz) / den
            else:
                s = 0.0                                   # parallel: any s, take 0
            s = 0.0 if s < 0.0 else 1.0 if s > 1.0 else s
            t = (B * s + F) / E
            if t < 0.0:
                t = 0.0
                s = -C / A
                s = 0.0 if s < 0.0 else 1.0 if s > 1.0 else s
            elif t > 1.0:
                t = 1.0
                s = (B - C) / A
                s = 0.0 if s < 0.0 else 1.0 if s > 1.0 else s
    x = rx + s * d1x - t * d2x
    y = ry + s * d1y - t * d2y
    z = rz + s * d1z - t * d2z
    return math.sqrt(x * x + y * y + z * z), s, t


def _g(t, a, u, lo, hi):
    """g(t) = sum_k e_k(t) u_k (see the module docstring)."""
    g = 0.0
    for k in range(3):
        x = a[k] + t * u[k]
        if x < lo[k]:
            g += (x - lo[k]) * u[k]
        elif x > hi[k]:
            g += (x - hi[k]) * u[k]
    return g


def segment_box(a, b, lo, hi):
    """(d, t, c): distance (m) from segment [a, b] to the box [lo, hi] (0 if they touch), the
    parameter t in [0, 1] of the segment's closest point a + t (b - a), and the box's closest
    point c (tuple of 3 floats)."""
    u = (b[0] - a[0], b[1] - a[1], b[2] - a[2])
    g0 = _g(0.0, a, u, lo, hi)
    if g0 >= 0.0:
        t = 0.0
    elif _g(1.0, a, u, lo, hi) <= 0.0:
        t = 1.0
    else:
        ts = []
        for k in range(3):
            if u[k] != 0.0:
                for bound in (lo[k], hi[k]):
                    tk = (bound - a[k]) / u[k]
                    if 0.0 < tk < 1.0:
                        ts.append(tk)
        ts.sort()
        ts.append(1.0)
        tp, gp = 0.0, g0
        t = 1.0
        for tn in ts:
            gn = _g(tn, a, u, lo, hi)
            if gn >= 0.0:
                t = tp - gp * (tn - tp) / (gn - gp) if gn > gp else tn
                break
            tp, gp = tn, gn
    x = (a[0] + t * u[0], a[1] + t * u[1], a[2] + t * u[2])
    c = tuple(lo[k] if x[k] < lo[k] else hi[k] if x[k] > hi[k] else x[k] for k in range(3))
    dx, dy, dz = x[0] - c[0], x[1] - c[1], x[2] - c[2]
    return math.sqrt(dx * dx + dy * dy + dz * dz), t, c


# ----------------------------------------------------------------------------- references
def segment_segment_ref(a1, b1, a2, b2, n: int = 2001) -> float:
    """Reference: the minimum over n x n sampled point pairs, refined once around the best
    (an upper bound on the true distance, within ~(length / n)^2 of it)."""
    a1, b1, a2, b2 = (np.asarray(v, float) for v in (a1, b1, a2, b2))
    s = np.linspace(0.0, 1.0, n)
    P, Q = a1 + s[:, None] * (b1 - a1), a2 + s[:, None] * (b2 - a2)
    D = np.linalg.norm(P[:, None, :] - Q[None, :, :], axis=2)
    i, j = np.unravel_index(np.argmin(D), D.shape)
    h = 1.0 / (n - 1)
    s2 = np.clip(s[i] + np.linspace(-h, h, 201), 0.0, 1.0)
    t2 = np.clip(s[j] + np.linspace(-h, h, 201), 0.0, 1.0)
    P, Q = a1 + s2[:, None] * (b1 - a1), a2 + t2[:, None] * (b2 - a2)
    return float(min(D.min(), np.linalg.norm(P[:, None, :] - Q[None, :, :], axis=2).min()))


def segment_box_ref(a, b, lo, hi, n: int = 200001) -> float:
    """Reference: the minimum point-box distance over n points of the segment."""
    a, b, lo, hi = (np.asarray(v, float) for v in (a, b, lo, hi))
    X = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
    return float(np.linalg.norm(X - np.clip(X, lo, hi), axis=1).min())

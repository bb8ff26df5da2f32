"""The device's Gauss-Newton forward kinematics compiled (numba), for the 1 kHz modes stage.

``SingleSample._gauss_newton`` (footteleop/device/fast.py) is the reference form: damped
Gauss-Newton on the six closure equations (4) in Python complex floats, the same damping
(1e-12), step tolerance (1e-15) and cap (50 iterations) as ``kinematics.forward_numerical``.
Noisy readings (any real unit's) leave the closed form's residual above 1e-12 m, so every
cycle with a bottomed spring runs it: ~36 us in Python on the shared VM, the modes stage's
tail. These kernels are the same iteration and the closure (``REFINE``: the closure of the closed
form, then Gauss-Newton when it misses) in one compiled call;
tests/test_device_fast.py checks the two agree to 1e-12.

Without numba (``GAUSS_NEWTON is None``, ``REFINE is None``) the reference form runs.
"""

from __future__ import annotations

import math

try:
    from numba import njit
except ImportError:  # pragma: no cover - only where numba is missing
    njit = None


def _gauss_newton_core(A, B, L, x, y, phi, damping, tol, n_iter, geo):
    """Gauss-Newton from (x, y, phi) on guide lengths L (6,) for base / mobile points A, B (6,)
    complex (m). Writes geo (6, 5) = (v_x, v_y, |v|, (R b)_x, (R b)_y) at the result and
    returns (x, y, phi, residual max_i |L_i(X) - L_i|, ok); ok False: the normal matrix was
    (near) singular (the caller lets LAPACK decide, as the reference does)."""
    n = A.shape[0]
    n_half = 0.5 * n
    for _ in range(n_iter):
        R = complex(math.cos(phi), math.sin(phi))
        p = complex(x, y)
        S = 0j
        Et = 0j
        g = 0j
        a22 = 0.0
        g2 = 0.0
        for i in range(n):
            rb = R * B[i]
            v = p + rb - A[i]
            Li = abs(v)
            e = v / Li
            t = (rb.conjugate() * e).imag
            r = Li - L[i]
            S += e * e
            Et += e * t
            a22 += t * t
            g += e * r
            g2 += t * r
        a00 = n_half + 0.5 * S.real + damping
        a11 = n_half - 0.5 * S.real + damping
        a01 = 0.5 * S.imag
        a02, a12 = Et.real, Et.imag
        a22 += damping
        g0, g1 = g.real, g.imag
        c00 = a11 * a22 - a12 * a12
        c01 = a02 * a12 - a01 * a22
        c02 = a01 * a12 - a02 * a11
        det = a00 * c00 + a01 * c01 + a02 * c02
        if not (det > 0.0 and det < math.inf):
            return x, y, phi, 0.0, False
        c11 = a00 * a22 - a02 * a02
        c12 = a01 * a02 - a00 * a12
        c22 = a00 * a11 - a01 * a01
        d0 = -(c00 * g0 + c01 * g1 + c02 * g2) / det
        d1 = -(c01 * g0 + c11 * g1 + c12 * g2) / det
        d2 = -(c02 * g0 + c12 * g1 + c22 * g2) / det
        x, y, phi = x + d0, y + d1, phi + d2
        if max(abs(d0), abs(d1), abs(d2)) < tol:
            break
    return x, y, phi, _closure_core(A, B, L, x, y, phi, geo), True


def _closure_core(A, B, L, x, y, phi, geo):
    """SingleSample._closure: max_i |L_i(X) - L_i| (m), geo (6, 5) written at X."""
    R = complex(math.cos(phi), math.sin(phi))
    p = complex(x, y)
    res = 0.0
    for i in range(A.shape[0]):
        rb = R * B[i]
        v = p + rb - A[i]
        Li = abs(v)
        r = abs(Li - L[i])
        if not r <= res:
            res = r
        geo[i, 0], geo[i, 1], geo[i, 2], geo[i, 3], geo[i, 4] = v.real, v.imag, Li, rb.real, rb.imag
    return res


def _refine_core(A, B, L, x, y, phi, closed_tol, damping, tol, n_iter, geo):
    """The closure at the closed form's (x, y, phi); Gauss-Newton from there when it misses by
    more than ``closed_tol`` (SingleSample._pose): (x, y, phi, residual, ok)."""
    res = _closure_core(A, B, L, x, y, phi, geo)
    if res > closed_tol:
        return _gauss_newton_core(A, B, L, x, y, phi, damping, tol, n_iter, geo)
    return x, y, phi, res, True


if njit is None:
    GAUSS_NEWTON = REFINE = None
else:
    _closure_core = njit(cache=True)(_closure_core)
    _gauss_newton_core = njit(cache=True)(_gauss_newton_core)
    GAUSS_NEWTON = _gauss_newton_core
    REFINE = njit(cache=True)(_refine_core)

"""Single-sample readings -> pose / modes in plain Python floats, for the 1 kHz teleop loop.

The batch forms (``pose_from_forces_batch``, ``modes_batch``) are vectorised numpy; called with
one row they pay ~100 us of per-call array overhead. ``SingleSample`` runs the same math on the
eight readings as Python floats (``math`` module), with no numpy temporaries:

1. validation: ``-force_tolerance <= f_i <= max_force`` for the eight floats (a NaN fails both
   comparisons, +-inf one of them); anything else (wrong shape, NaN, ...) goes to
   ``FootInterface.check_forces`` for the usual ForceError message.
2. Hooke, eq. (7): ``L_i = L_0i + clip((f_ci - f_0i)/k_i, -s0, travel)``.
3. FK exactly as ``forward_kinematics_batch(method="auto")`` decides: closed form (eq. (5)
   analogue, docs/device.md) for the symmetric layout; when the six closure equations (4) miss by
   more than 1e-12 m (noisy or inconsistent lengths) Gauss-Newton from the closed form, with the
   same damping (1e-12), step tolerance (1e-15) and iteration cap (50) as ``forward_numerical``;
   numerical from home for a non-symmetric geometry. Same KinematicsError conditions.
4. pitch, eqs. (8)-(10), and the modes of ``modes.mode_state`` (bottomed springs, excess wrench
   ``sum lambda_i dL_i/dX``, isometric shares, pitch stop).

Results equal the batch row to ~1 ulp (tested to 1e-12 on readings inside and beyond the
boundary, clean and noisy; flags exactly): not bit for bit, because ``math.asin``/``math.hypot``
and numpy's SIMD ``arcsin``/``hypot`` may round differently in the last bit, as may the 3 x 3
solve (Cramer here, LAPACK there).

The parameters are snapshotted from the FootInterface when it is built (its config is frozen).
"""

from __future__ import annotations

from math import asin, cos, pi, sin, sqrt

import numpy as np

from ..errors import ForceError, KinematicsError
from . import kinematics as kin
from .modes import ModeState

_SHAPE8 = (8,)
_F64 = np.dtype(np.float64)
_CLOSED_TOL = 1e-12  # m: closure residual above which "auto" refines with Gauss-Newton (interface.py)
_GN_DAMPING = 1e-12  # as kinematics.forward_numerical
_GN_TOL = 1e-15
_GN_ITER = 50


def fk_tolerance(cfg, deflection):
    """The closure residual (m) a reading may leave: fk_tolerance + fk_tolerance_per_deflection
    x the largest spring deflection |L_i - L_0i| (m). The second term is the unit's own
    tolerances, which the nominal model does not know: a spring rate within +-10 %, cell gain and
    cross-talk ~1 % (3 sigma ~3 % each) make a length error proportional to the deflection
    (docs/device.md, "Forward kinematics")."""
    return cfg.fk_tolerance + cfg.fk_tolerance_per_deflection * deflection


def fk_message(i, res, tol) -> str:
    return (f"forward_kinematics: no pose produces the guide lengths of row {i} (closure residual "
            f"{res * 1e3:.3g} mm > {tol * 1e3:.3g} mm allowed at this deflection); check the "
            "readings/geometry")


class ModesScratch:
    """Preallocated result of ``FootInterface.modes(f, out=scratch)``, overwritten on each call.

    ``.state`` is the ModeState whose arrays (pose (4,), isometric (4,) bool, excess (4,),
    bottomed (6,) bool) are written in place; ``modes(..., out=s)`` returns ``s.state``. Copy
    what you need to keep: the next call overwrites it.
    """

    __slots__ = ("pose", "isometric", "excess", "bottomed", "state")

    def __init__(self):
        self.pose = np.zeros(4)
        self.isometric = np.zeros(4, dtype=bool)
        self.excess = np.zeros(4)
        self.bottomed = np.zeros(6, dtype=bool)
        self.state = ModeState(self.pose, self.isometric, self.excess, self.bottomed)


class SingleSample:
    """Float-only ``pose_from_forces`` / ``modes`` for one reading (8,), same results as the batch row."""

    def __init__(self, dev):
        cfg = dev.config
        self._dev = dev
        self._lo, self._hi = -float(cfg.force_tolerance), float(cfg.max_force)
        # per spring: a_i, b_i as complex numbers (m) and Hooke (f_0, k, L_0); lengths clip to [-s0, travel]
        self._cpts = tuple(
            (complex(float(a[0]), float(a[1])), complex(float(b[0]), float(b[1])))
            for a, b in zip(dev.base_points, dev.mobile_points)
        )
        # the compiled Gauss-Newton (footteleop/device/kernel.py) and its buffers; warmed up
        # at the end of __init__ so no control cycle waits for numba
        from .kernel import GAUSS_NEWTON, REFINE

        self._gn, self._refine = GAUSS_NEWTON, REFINE
        self._gn_a = np.array([a for a, _ in self._cpts], complex)
        self._gn_b = np.array([b for _, b in self._cpts], complex)
        self._gn_L = np.zeros(len(self._cpts))
        self._gn_geo = np.zeros((len(self._cpts), 5))
        self._hooke = tuple(
            (float(f0), float(k), float(L0)) for f0, k, L0 in zip(cfg.pretension, cfg.k, dev.home_lengths)
        )
        self._s0, self._travel = float(cfg.s0), float(cfg.travel)
        fb = cfg.pretension + cfg.k * cfg.travel  # as modes.mode_state
        self._fb = tuple(float(v) for v in fb)
        self._fb_on = tuple(float(v) for v in fb - cfg.bottom_tolerance)
        self._ws = tuple(float(v) for v in cfg.workspace[:3])
        self._share = float(cfg.isometric_share)
        self._b7, self._b8 = float(cfg.levers[0]), float(cfg.levers[1])
        self._k7, self._k8 = float(cfg.k_pitch[0]), float(cfg.k_pitch[1])
        self._stop = float(cfg.theta_stop)
        self._stop_tol = float(cfg.bottom_tolerance * min(cfg.levers))
        self._fk_tol = float(cfg.fk_tolerance)
        self._fk_rel = float(cfg.fk_tolerance_per_deflection)
        lay = dev.layout
        if lay is None:
            self._closed = None
        else:
            self._closed = (float(lay.Aa), float(lay.B), float(lay.Am), float(lay.Bm), 8.0 * lay.P)
        if self._gn is not None:     # compile (or load numba's cache) now, not in a cycle
            home = [L0 for _, _, L0 in self._hooke]
            self._gauss_newton(0.0, 0.0, 0.0, home)
            if self._closed is not None:
                self._refine(self._gn_a, self._gn_b, self._gn_L, 0.0, 0.0, 0.0, _CLOSED_TOL,
                             _GN_DAMPING, _GN_TOL, _GN_ITER, self._gn_geo)

    # ------------------------------------------------------------------ public
    def pose_from_forces(self, forces, out: np.ndarray | None = None) -> np.ndarray:
        """(x, y, phi, theta) (4,) m, rad; written into ``out`` (4,) float64 if given."""
        f = self._readings(forces, "pose_from_forces")
        x, y, phi, theta, _ = self._pose(f)
        if out is None:
            return np.array((x, y, phi, theta))
        out[0], out[1], out[2], out[3] = x, y, phi, theta
        return out

    def modes(self, forces, out: ModesScratch | None = None, pose: bool = True) -> ModeState:
        """ModeState for one reading (8,), as ``modes.mode_state`` on the batch row.

        pose=False: skip the forward kinematics when no spring is bottomed (x, y, phi are then
        elastic with zero excess whatever the pose: the excess sums over bottomed springs only);
        ``.pose`` is NaN then. The flags and the excess are the same as with pose=True.
        """
        f = self._readings(forces, "modes")
        fb, fb_on = self._fb, self._fb_on
        bot = [f[i] >= fb_on[i] for i in range(6)]
        if pose or True in bot:
            x, y, phi, theta, geo = self._pose(f)
        else:
            x = y = phi = theta = float("nan")
        e0 = e1 = e2 = 0.0
        iso0 = iso1 = iso2 = False
        if True in bot:
            # dL_i/dX rows [e_x, e_y, det(R b_i, e_i)] at the pose (kinematics.length_jacobian)
            n0 = n1 = n2 = 0.0
            for i in range(6):
                if bot[i]:
                    vx, vy, Li, rbx, rby = geo[i]
                    ex, ey = vx / Li, vy / Li
                    t = rbx * ey - rby * ex
                    lam = f[i] - fb[i]
                    if lam > 0.0:
                        e0 += lam * ex
                        e1 += lam * ey
                        e2 += lam * t
                    n0 += ex
                    n1 += ey
                    n2 += t
            w0, w1, w2 = self._ws
            n0, n1, n2 = n0 * w0, n1 * w1, n2 * w2
            norm = sqrt(n0 * n0 + n1 * n1 + n2 * n2)
            if norm > 0.0:
                thr = self._share
                iso0, iso1, iso2 = abs(n0) / norm >= thr, abs(n1) / norm >= thr, abs(n2) / norm >= thr
        M = f[6] * self._b7 - f[7] * self._b8
        aM = abs(M)
        lim = (self._k7 if M > 0 else self._k8) * self._stop
        e3 = (1.0 if M > 0 else -1.0 if M < 0 else 0.0) * max(aM - lim, 0.0)
        iso3 = aM >= lim - self._stop_tol
        if out is None:
            return ModeState(
                pose=np.array((x, y, phi, theta)),
                isometric=np.array((iso0, iso1, iso2, iso3)),
                excess=np.array((e0, e1, e2, e3)),
                bottomed=np.array(bot),
            )
        p, iso, ex = out.pose, out.isometric, out.excess
        p[0], p[1], p[2], p[3] = x, y, phi, theta
        iso[0], iso[1], iso[2], iso[3] = iso0, iso1, iso2, iso3
        ex[0], ex[1], ex[2], ex[3] = e0, e1, e2, e3
        out.bottomed[:] = bot
        return out.state

    # ------------------------------------------------------------------ steps
    def _readings(self, forces, what: str) -> list:
        """Eight validated readings as Python floats; bad input raises the batch path's ForceError."""
        if forces.__class__ is np.ndarray and forces.shape == _SHAPE8 and forces.dtype == _F64:
            f = forces.tolist()
        else:
            F = np.asarray(forces, dtype=float)
            if F.shape != _SHAPE8:
                F = self._dev.check_forces(F)  # raises for anything but (n, 8)
                raise ForceError(f"{what}: expected shape (8,), got {F.shape}; use {what}_batch")
            f = F.tolist()
        lo, hi = self._lo, self._hi
        f0, f1, f2, f3, f4, f5, f6, f7 = f
        if not (
            lo <= f0 <= hi and lo <= f1 <= hi and lo <= f2 <= hi and lo <= f3 <= hi
            and lo <= f4 <= hi and lo <= f5 <= hi and lo <= f6 <= hi and lo <= f7 <= hi
        ):  # NaN fails every comparison, +-inf one bound: the full check names the problem
            self._dev.check_forces(np.asarray(f, dtype=float))
            raise ForceError(f"{what}: readings {f} rejected; pass 8 finite readings in N")  # unreachable
        return f

    def _pose(self, f: list):
        """(x, y, phi, theta, geo): geo[i] = (v_x, v_y, |v|, (R b)_x, (R b)_y) at the returned pose."""
        s0, travel = self._s0, self._travel
        L = []
        for (f0, k, L0), fi in zip(self._hooke, f):
            d = (fi - f0) / k
            if d < -s0:
                d = -s0
            elif d > travel:
                d = travel
            L.append(L0 + d)
        closed = self._closed
        if closed is None:
            x, y, phi, res, geo = self._gauss_newton(0.0, 0.0, 0.0, L)
        elif self._refine is not None:      # closure + Gauss-Newton compiled (device/kernel.py)
            x, y, phi = self._forward_closed(closed, L)
            Lb = self._gn_L
            Lb[:] = L
            x, y, phi, res, ok = self._refine(self._gn_a, self._gn_b, Lb, x, y, phi, _CLOSED_TOL,
                                              _GN_DAMPING, _GN_TOL, _GN_ITER, self._gn_geo)
            if not ok:
                x, y, phi, res, geo = self._numerical_fallback(x, y, phi, L)
            else:
                geo = self._gn_geo.tolist()
        else:
            x, y, phi = self._forward_closed(closed, L)
            res, geo = self._closure(x, y, phi, L)
            if res > _CLOSED_TOL:
                x, y, phi, res, geo = self._gauss_newton(x, y, phi, L)
        dmax = 0.0
        for Li, (_, _, L0) in zip(L, self._hooke):
            d = abs(Li - L0)
            if d > dmax:
                dmax = d
        tol = self._fk_tol + self._fk_rel * dmax      # interface.fk_tolerance
        if res > tol or abs(phi) >= pi / 2:
            raise KinematicsError(fk_message(0, res, tol))
        M = f[6] * self._b7 - f[7] * self._b8
        theta = M / (self._k7 if M > 0 else self._k8)
        stop = self._stop
        theta = -stop if theta < -stop else stop if theta > stop else theta
        return x, y, phi, theta, geo

    @staticmethod
    def _forward_closed(closed, L):
        """kinematics.forward_closed on floats (same operation order)."""
        Aa, B, Am, Bm, P8 = closed
        q0, q1, q2, q3, q4, q5 = (v * v for v in L)
        E = q3 + q4 - q2 - q5
        F = q2 + q4 - q3 - q5
        G = q1 - q0
        s = E / P8
        if abs(s) > 1.0:
            raise KinematicsError(
                "guide lengths imply |sin(phi)| > 1: no pose produces them; check the length/force inputs"
            )
        c = sqrt(1.0 - s * s)
        m11, m12 = Am * c - Aa, Am * s
        m21, m22 = Bm * s, B - Bm * c
        det = m11 * m22 - m12 * m21
        r1, r2 = F / 8.0, G / 4.0
        return (r1 * m22 - m12 * r2) / det, (m11 * r2 - m21 * r1) / det, asin(s)

    def _closure(self, x, y, phi, L):
        """max_i |L_i(X) - L_i| (m) and the guide geometry at X (kinematics.guide_vectors).

        Points as complex numbers: R b_i = (c + i s) b_i and |v_i| = hypot round exactly as
        kinematics.rotate / np.hypot do (same products and sums).
        """
        R = complex(cos(phi), sin(phi))
        p = complex(x, y)
        res = 0.0
        geo = []
        for (a, b), Lt in zip(self._cpts, L):
            rb = R * b
            v = p + rb - a
            Li = abs(v)
            r = abs(Li - Lt)
            if not r <= res:  # NaN propagates, as np.max
                res = r
            geo.append((v.real, v.imag, Li, rb.real, rb.imag))
        return res, geo

    def _gauss_newton(self, x, y, phi, L):
        """``_gauss_newton_reference`` compiled (footteleop/device/kernel.py) when numba is there;
        the same result to ~1 ulp per iteration (tests/test_device_fast.py)."""
        gn = self._gn
        if gn is None:
            return self._gauss_newton_reference(x, y, phi, L)
        Lb = self._gn_L
        Lb[:] = L
        x, y, phi, res, ok = gn(self._gn_a, self._gn_b, Lb, x, y, phi, _GN_DAMPING, _GN_TOL,
                                _GN_ITER, self._gn_geo)
        if not ok:
            return self._numerical_fallback(x, y, phi, L)  # (near) singular: let LAPACK decide
        return x, y, phi, res, self._gn_geo.tolist()

    def _gauss_newton_reference(self, x, y, phi, L):
        """kinematics.forward_numerical on floats: damped Gauss-Newton, same damping/tolerance/cap.

        Complex arithmetic for the geometry; the normal matrix A^T A uses |e_i| = 1
        (a00 + a11 = 6), which changes only its last bits, not the fixed point A^T r = 0.
        Solved by Cramer's rule (A^T A is symmetric positive definite).
        """
        cpts = self._cpts
        n_half = 0.5 * len(cpts)
        for _ in range(_GN_ITER):
            R = complex(cos(phi), sin(phi))
            p = complex(x, y)
            S = Et = g = 0j
            a22 = g2 = 0.0
            for (a, b), Lt in zip(cpts, L):
                rb = R * b
                v = p + rb - a
                Li = abs(v)
                e = v / Li
                t = (rb.conjugate() * e).imag  # det(R b_i, e_i)
                r = Li - Lt
                S += e * e  # sum (ex^2 - ey^2) + 2i sum ex ey
                Et += e * t
                a22 += t * t
                g += e * r
                g2 += t * r
            a00 = n_half + 0.5 * S.real + _GN_DAMPING
            a11 = n_half - 0.5 * S.real + _GN_DAMPING
            a01 = 0.5 * S.imag
            a02, a12 = Et.real, Et.imag
            a22 += _GN_DAMPING
            g0, g1 = g.real, g.imag
            c00 = a11 * a22 - a12 * a12
            c01 = a02 * a12 - a01 * a22
            c02 = a01 * a12 - a02 * a11
            det = a00 * c00 + a01 * c01 + a02 * c02
            if not (det > 0.0 and det < float("inf")):
                return self._numerical_fallback(x, y, phi, L)  # (near) singular: let LAPACK decide
            c11 = a00 * a22 - a02 * a02
            c12 = a01 * a02 - a00 * a12
            c22 = a00 * a11 - a01 * a01
            d0 = -(c00 * g0 + c01 * g1 + c02 * g2) / det
            d1 = -(c01 * g0 + c11 * g1 + c12 * g2) / det
            d2 = -(c02 * g0 + c12 * g1 + c22 * g2) / det
            x, y, phi = x + d0, y + d1, phi + d2
            if max(abs(d0), abs(d1), abs(d2)) < _GN_TOL:
                break
        res, geo = self._closure(x, y, phi, L)
        return x, y, phi, res, geo

    def _numerical_fallback(self, x, y, phi, L):
        dev = self._dev
        X, res = kin.forward_numerical(dev.base_points, dev.mobile_points, np.array([L]), np.array([[x, y, phi]]))
        x, y, phi = (float(v) for v in X[0])
        return (x, y, phi, *self._closure(x, y, phi, L))

"""Hybrid position/rate law per RCM coordinate (bubble technique, Dominjon et al. 2005).

For coordinate j (pan, tilt, insertion, roll) driven by foot DOF i = src[j], with sign s_j,
position gain g_j, rate gain k_j, rate clamp w_max_j, limits [lo_j, hi_j]:

    position part   p_j(t) = s_j g_j (u_j(t) - u0_j)                     (elastic, m or rad)
    rate part       w_j(t) = a(t) clip(s_j k_j e_i(t), -w_max_j, w_max_j) (isometric, per s)
                    rho_j(t) = integral of w~_j from the latch time
    command         r_j(t) = clip(r0_j + p_j(t) + rho_j(t), lo_j, hi_j)

u is the foot command in [-1, 1] (deadband.py), e the device's isometric excess (N or N m,
signed along the DOF, 0 in elastic mode and continuous from 0 at the boundary), (r0, u0) the
references latched at engage, a(t) = min(1, (t - t_latch) / T_ramp) the engage ramp.

No switching: both parts are always summed. In elastic mode e = 0, so w = 0 and the law is pure
position control; beyond the boundary the foot stops (u stops changing) and the rate part takes
over from w = 0 because e starts at 0. r is therefore continuous (u continuous, rho an integral)
and its velocity dr/dt = s g du/dt + w~ is continuous too wherever the foot's velocity is: the
mode change adds no term that jumps. Proof and test: docs/teleop.md, tests/test_command_law.py.

Limits without wind-up (conditional integration with a brake zone of width b_j = w_max_j T_brake):

    w~_j = min(w_j,  w_max_j sat((hi_j - r_raw_j) / b_j))   when w_j > 0
    w~_j = max(w_j, -w_max_j sat((r_raw_j - lo_j) / b_j))   when w_j < 0,   sat(x) = clip(x, 0, 1)

with r_raw = r0 + p + rho. Outward rate fades linearly to 0 at the limit (velocity stays
continuous, no overshoot for dt <= T_brake) and never integrates past it, so backing out of a
limit responds at once. The position part is saturated by the final clip only (stateless).

Coupled tilt floor (robots/scene.toml [rcm] tilt_floor_shallow / tilt_floor_depth,
footteleop/tilt_floor.py). Tilt's lower limit depends on this cycle's insertion command:

    lo_tilt(t) = max(lo_tilt, F(r_ins(t))),   F(i) = tilt_lo + s max(0, i_c - i)   (rad; i in m)

r_ins is computed first (it does not depend on tilt), then tilt with lo_tilt(t) in both its
brake (the outward rate fades to 0 at the coupled floor, so rho never integrates below it and
backing out of a push into it responds at once) and its clip. F is continuous (slope s rad/m,
a kink at i_c), so lo_tilt(t) is continuous wherever r_ins is, and so is r_tilt =
clip(r_raw_tilt, lo_tilt(t), hi_tilt). When the insertion is withdrawn with tilt on the floor,
the clip carries tilt up: dr_tilt/dt = -s dr_ins/dt for r_ins < i_c (a velocity that steps by
s dr_ins/dt where r_ins crosses i_c: Ruckig's jerk limit smooths it downstream). rho is not
changed by the carrying (the operator's mapping is kept): pushing the insertion back in brings
tilt back down to r_raw_tilt, and the rate part reports w~_tilt = 0 while tilt sits on the floor
(as on any limit). No floor (keys absent): lo_tilt(t) = lo_tilt, the plain box.
"""

from __future__ import annotations

import math

import numpy as np


class HybridLaw:
    """The law above, vectorised over the 4 coordinates.

    ``latch(u, t)``: take the current command as r0, ``u`` as u0, reset rho, restart the ramp.
    ``resume(t)``: restart the ramp only (after a short fault hold: the references are kept).
    ``step(u (4,), excess (4,) in D order, t, dt) -> (r, w)``: the command r (4,) and the
    rate part's velocity w~ (4,), 0 where r sits on a limit. ``hold()`` keeps r, w = 0.
    Returned arrays are internal buffers (copy to keep them).
    """

    def __init__(self, source, sign, gain, rate_gain, rate_max, lo, hi,
                 engage_ramp: float = 0.25, limit_brake: float = 0.10, r_init=None,
                 tilt_floor=None):
        self.source = np.asarray(source, dtype=np.intp)
        self.sign = np.asarray(sign, dtype=float)
        self.sg = self.sign * np.asarray(gain, dtype=float)
        self.sk = self.sign * np.asarray(rate_gain, dtype=float)
        self.rate_max = np.asarray(rate_max, dtype=float)
        self.lo = np.asarray(lo, dtype=float)
        self.hi = np.asarray(hi, dtype=float)
        self.engage_ramp = float(engage_ramp)
        # the coupled tilt floor (module docstring; footteleop.tilt_floor.TiltFloor or None);
        # _floor: its constants for step_floats' inlined TiltFloor.at
        self.tilt_floor = tilt_floor
        self._floor = (None if tilt_floor is None else
                       (tilt_floor.tilt_lo, tilt_floor.depth, tilt_floor.slope))
        # coordinate order of the step: insertion (2) before tilt (1), whose limit depends on it
        self._order = (0, 2, 1, 3) if tilt_floor is not None else tuple(range(len(self.lo)))
        self._inv_brake = (1.0 / (self.rate_max * limit_brake) if limit_brake > 0
                           else np.full(len(self.lo), np.inf))
        n = len(self.lo)
        # the per-cycle step runs on Python floats (4 coordinates: each NumPy call on a (4,)
        # array costs more than its arithmetic); the arrays below stay the public state
        self._consts = list(zip(self.source.tolist(), self.sg.tolist(), self.sk.tolist(),
                                self.rate_max.tolist(), self.lo.tolist(), self.hi.tolist(),
                                np.broadcast_to(self._inv_brake, (n,)).tolist()))
        self.r0 = np.zeros(n)
        self.u0 = np.zeros(n)
        self.rho = np.zeros(n)
        self.r = np.zeros(n)
        self.w = np.zeros(n)
        self._raw = np.zeros(n)
        self._a = np.zeros(n)
        self._b = np.zeros(n)
        self.t_latch = 0.0
        self.latches = 0
        self.reset(np.zeros(n) if r_init is None else r_init)

    @classmethod
    def from_config(cls, cfg, r_init=None) -> "HybridLaw":
        a = cfg.arrays()
        return cls(a["source"], a["sign"], a["gain"], a["rate_gain"], a["rate_max"], a["lo"],
                   a["hi"], cfg.engage_ramp, cfg.limit_brake, r_init,
                   cfg.tilt_floor)

    def tilt_lower(self, insertion: float) -> float:
        """Tilt's lower limit (rad) at ``insertion`` (m): max(lo_tilt, F(insertion))."""
        lo = self._consts[1][4]                      # the float copy step_floats uses
        if self.tilt_floor is None:
            return lo
        f = self.tilt_floor.at(insertion)
        return f if f > lo else lo

    def clip(self, r, out=None) -> np.ndarray:
        """r (4,) clipped to the limits: the box, then tilt onto max(lo_tilt, F(r_ins)) with
        r_ins already clipped (F <= F(lo_ins) < hi_tilt, so the box still holds)."""
        out = np.empty(len(self.lo)) if out is None else out
        np.minimum(np.maximum(np.asarray(r, dtype=float), self.lo), self.hi, out=out)
        if self._floor is not None:
            lo_t = self.tilt_lower(float(out[2]))
            if out[1] < lo_t:
                out[1] = lo_t
        return out

    def reset(self, r, t: float = 0.0) -> None:
        """Start over at command ``r`` (clipped to the limits), u0 = 0."""
        self.clip(r, out=self.r)
        self.r0[:] = self.r
        self.u0[:] = 0.0
        self.rho[:] = 0.0
        self.w[:] = 0.0
        self.t_latch = t

    def latch(self, u, t: float, r0=None) -> None:
        """Re-latch: r0 = ``r0`` (clipped to the limits; default the current command r), u0 = u,
        rho = 0. ``latches`` counts the calls (the clutch's own mapping changes)."""
        if r0 is None:
            self.r0[:] = self.r
        else:
            self.clip(r0, out=self.r0)
        self.latches += 1
        self.u0[:] = u
        self.rho[:] = 0.0
        self.t_latch = t

    def resume(self, t: float) -> None:
        self.t_latch = t

    def hold(self):
        self.w[:] = 0.0
        return self.r, self.w

    def back_calculate(self, u, lo, hi) -> bool:
        """Anti-windup from the arm (back-calculation; off by default, docs/teleop.md "What the
        arm cannot follow": it shifts the operator's mapping, which teleop/saturation.py does not).

        Where the last command r_j lies outside [lo_j, hi_j] (the arm's achieved coordinates
        plus a margin, footteleop.teleop.windup), shift rho_j so that r_raw_j = r0_j + s_j g_j
        (u_j - u0_j) + rho_j lands on the violated bound, and r_j with it (still clipped to the
        limits). The reference then stays with the arm instead of integrating away, and
        reversing the foot moves it back at once. ``u`` (4,) is the foot command of the last
        step. Returns True when any coordinate moved."""
        moved = False
        for j in range(len(self.r)):
            r = float(self.r[j])
            b = hi[j] if r > hi[j] else lo[j] if r < lo[j] else None
            if b is None:
                continue
            raw = (float(u[j]) - self.u0[j]) * self.sg[j] + self.r0[j] + self.rho[j]
            self.rho[j] += b - raw
            self.r[j] = min(max(b, self.lo[j]), self.hi[j])
            moved = True
        if moved and self._floor is not None:
            self.clip(self.r, out=self.r)
        return moved

    def step(self, u, excess, t: float, dt: float):
        u = u.tolist() if isinstance(u, np.ndarray) else [float(v) for v in u]
        e = excess.tolist() if isinstance(excess, np.ndarray) else [float(v) for v in excess]
        return self.step_floats(u, e, t, dt)

    def step_floats(self, u: list, excess: list, t: float, dt: float):
        """:meth:`step` with u (4,) and excess (4,) as lists of floats (the pipeline's path).

        Per coordinate, in the order of the equations in the module docstring; min/max are
        written as comparisons that, like np.minimum/np.maximum, pass a NaN through."""
        ramp = 1.0
        if self.engage_ramp > 0:
            ramp = (t - self.t_latch) / self.engage_ramp
        consts = self._consts
        u0l, r0l = self.u0.tolist(), self.r0.tolist()
        r_out, w_out, rho_out = [0.0] * len(consts), [0.0] * len(consts), self.rho.tolist()
        fl = self._floor
        for j in self._order:
            src, sg, sk, wm, lo, hi, ib = consts[j]
            if j == 1 and fl is not None:            # coupled tilt floor at this r_ins
                d = fl[1] - r_out[2]
                f = fl[0] + fl[2] * d if d > 0.0 else fl[0]
                lo = f if f > lo else lo
            rho = rho_out[j]
            raw = (u[j] - u0l[j]) * sg + r0l[j] + rho   # r_raw before this step's integration
            w = excess[src] * sk                     # rate part: clip(s k e, +-w_max) * ramp
            # w = 0 (elastic mode, the common case) stays 0 through the brake zone (0 <= a,
            # b <= 0) and integrates nothing: skip it
            if w != 0.0:
                w = wm if w > wm else w
                w = -wm if w < -wm else w
                if ramp < 1.0:
                    w *= ramp if ramp > 0.0 else 0.0
                a = hi - raw                         # brake zone: largest outward (+) rate
                # no brake zone (limit_brake = 0, ib = inf) is a hard stop; 0 * inf would be NaN
                a = (1.0 if a > 0.0 else 0.0) if ib == math.inf else a * ib
                a = 1.0 if a > 1.0 else a
                a = (0.0 if a < 0.0 else a) * wm
                b = raw - lo                         # largest outward (-) rate, magnitude
                b = (1.0 if b > 0.0 else 0.0) if ib == math.inf else b * ib
                b = 1.0 if b > 1.0 else b
                b = -((0.0 if b < 0.0 else b) * wm)
                w = w if w <= a else a
                w = w if w >= b else b
                a = w * dt                           # integrate and saturate
                rho += a
                raw += a
            r = hi if raw > hi else raw
            r = lo if r < lo else r
            if r != raw:                             # held on a limit by the clip: no rate velocity
                w *= 0.0
            r_out[j] = r
            w_out[j] = w
            rho_out[j] = rho
        self.r[:] = r_out
        self.w[:] = w_out
        self.rho[:] = rho_out
        return self.r, self.w

    def batch(self, u, excess, t, dt) -> tuple[np.ndarray, np.ndarray]:
        """(n, 4) commands and rate velocities; the same as :meth:`step` row by row."""
        t = np.asarray(t, dtype=float)
        R = np.zeros((len(t), len(self.r)))
        W = np.zeros_like(R)
        dts = np.broadcast_to(np.asarray(dt, dtype=float), t.shape)
        for k in range(len(t)):
            r, w = self.step(u[k], excess[k], float(t[k]), float(dts[k]))
            R[k] = r
            W[k] = w
        return R, W

"""``RcmIK``: one damped least-squares step per control cycle (1 kHz) about a trocar.

Task (6 rows, all expressed in the tool-tip frame, Jacobian J = pin LOCAL frame Jacobian at the tip):

    RCM   (2)  w = R^T (c - t), the trocar seen from the tip; the shaft is the tip's z axis, so
               w_x = w_y = 0 means the shaft passes through the trocar c. Exact derivative:
               dw/dt = -v - omega x w  =>  rows  J_v,x + w_z J_w,y - w_y J_w,z  and
                                                   J_v,y + w_x J_w,z - w_z J_w,x   (sign folded into e)
    tip   (3)  e_p = R^T (t* - t), rows J_v (local linear velocity)
    roll  (1)  e_roll = angle about z of R^T R*, row J_w,z

RCM + tip position fix the shaft line, roll fixes the rest, so this is the full 6-D pose implied
by r. The rows are solved in two priority levels (Siciliano & Slotine 1991, damped):

    level 1 (5 rows): RCM (weight ``rcm_weight``) + tip position, the instrument's line and depth
    level 2 (1 row):  roll about the shaft, in what level 1 leaves free
    level 3:          posture toward q_home + joint-limit push, in what is left (1-D self-motion)

so when a target cannot be reached the solver gives up roll first, then tip, and the incision
last. Why roll is last: joint 7 turns the shaft about itself, so roll lands almost entirely on
q7, and pan couples into q7 as well (from home, pan +-60 deg moves q7 by up to -+95..125 deg on
the posture branch, docs/teleop-ik.md). Where pan + roll need more than q7's range, the other
joints can only make roll through the elbow self-motion, at ~0.1 rad of roll per rad of joints 1
and 3 near the posture branch; a single weighted solve then spends the whole velocity budget on
that swivel and, scaled down as one vector, lets the tip fall behind (18.5 mm on subject 9).

Step (W the row weights, J_w = W T J split into J1 (5 rows) and j2 (roll row), e1, e2 likewise):

    z   = dt (k_post (q_home - q) + k_lim g_lim(q))           posture + joint-limit push
    A1  = J1 J1^T + mu^2 I;  [x, y] = A1^-1 [e1 - J1 z, J1 j2^T]   (5x5 Cholesky, LAPACK dposv)
    dq1 = z + J1^T x                                           level 1 (+ posture)
    jt  = j2 - y^T J1  (= N1 j2^T, N1 = I - J1^T A1^-1 J1)     roll row inside level 1's nullspace
    dqr = jt (e2 - j2 dq1) / (jt jt^T + mu^2)                  level 2
    dq  = dq1 + s dqr,   s in [0, 1]

Singularities: m = sqrt(det(Js Js^T)) / m_home, the manipulability (Yoshikawa) of the arm's tip
Jacobian Js (angular rows times ``singular_length``) relative to home; the RCM task is singular
exactly where Js is, or at zero insertion. Below ``manipulability_slow`` the tip and roll error are
scaled by a factor falling linearly to ``min_scale`` at ``manipulability_stop`` (MoveIt Servo's
rule, with manipulability in place of its condition number: one 6x6 Cholesky instead of an SVD),
and the damping grows as mu^2 = lam0^2 + lam_s^2 a^2 with a the same 0..1 ramp (Nakamura's
variable damping). It is a function of q, so the slow-down is smooth and stateless, and never 0,
so the user can back out. Limits, in this order, every cycle:
  1. position: joints whose step would cross q_limit -/+ margin are fixed at that bound and both
     levels are re-solved with the remaining joints (a small active set, at most nq passes);
  2. velocity: the roll share goes first: s is the largest value in [0, 1] with
     |dq1_i + s dqr_i| <= v_max_i dt; only if dq1 alone is too fast is it scaled by one common
     factor (direction kept, so the RCM stays satisfied to first order) and s = 0;
  3. a final clip to the box guarantees both limits (ruckig community has no position limits).
Reported errors are those of the input q against this cycle's target (m, rad for roll): they
include one cycle of target motion.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from .rcm import RcmFrame

_EYE5 = np.eye(5)

DEFAULTS = {
    "dt": 1e-3, "velocity_scale": 0.9, "position_margin": math.radians(1.0),
    "rcm_weight": 10.0, "roll_length": 0.10, "damping": 1e-4, "singular_damping": 0.01,
    "singular_length": 0.3, "manipulability_slow": 0.3,
    "manipulability_stop": 0.05, "min_scale": 0.1,
    "posture_gain": 2.0, "limit_gain": 5.0, "limit_zone": math.radians(10.0),
    "max_tip_step": 0.002, "max_roll_step": 0.01, "min_insertion": 0.01, "shaft_reserve": 0.05,
}


class IKResult(NamedTuple):
    q: np.ndarray          # (nq,) rad, the new configuration
    dq: np.ndarray         # (nq,) rad, the step taken (q_new - q)
    rcm_error: float       # m, trocar to shaft line at the input q
    tip_error: float       # m, tip to target tip at the input q
    scale: float           # singularity speed factor in [min_scale, 1]
    limited: bool          # a position or velocity limit shaped this step
    manipulability: float  # of the arm's tip Jacobian at the input q, relative to q_home
    roll_error: float = 0.0  # rad, |roll target - roll| at the input q (roll yields first)


class IKRun(NamedTuple):
    q: np.ndarray          # (n, nq)
    dq: np.ndarray         # (n, nq)
    rcm_error: np.ndarray  # (n,) m
    tip_error: np.ndarray  # (n,) m
    scale: np.ndarray      # (n,)
    limited: np.ndarray    # (n,) bool
    manipulability: np.ndarray  # (n,)
    roll_error: np.ndarray      # (n,) rad


class RcmIK:
    """Differential IK for ``arm`` (footteleop.robot.Arm) about its trocar.

    Parameters default to the ``[ik]`` section of robots/scene.toml (pass ``config=scene.ik``)
    and may be overridden by keyword. ``rcm_limits`` (4, 2) clamps r targets (None: no clamp).
    """

    def __init__(self, arm, dt: float | None = None, config: dict | None = None,
                 rcm_limits: np.ndarray | None = None, **overrides):
        p = {**DEFAULTS, **(config or {}), **overrides}
        if dt is not None:
            p["dt"] = dt
        self.params = p
        self.arm = arm
        self.model, self.data = arm.model, arm.model.createData()
        self.frame = arm.tool_frame
        self.nq = arm.model.nq
        self.dt = float(p["dt"])
        self.q_home = np.asarray(arm.q_home, float).copy()
        self.trocar = np.asarray(arm.trocar, float).copy()
        pin.framesForwardKinematics(self.model, self.data, self.q_home)
        self.rcm = RcmFrame(self.trocar, self.data.oMf[self.frame].rotation.copy())
        self.rcm_limits = None if rcm_limits is None else np.asarray(rcm_limits, float)
        m = p["position_margin"]
        self.q_lo, self.q_hi = arm.q_min + m, arm.q_max - m          # soft position box
        self.q_min, self.q_max = arm.q_min.copy(), arm.q_max.copy()  # hard (URDF)
        self.v_step = arm.v_max * p["velocity_scale"] * self.dt       # rad per cycle
        self._zone = p["limit_zone"]
        self._ins_lo = p["min_insertion"]
        self._ins_hi = arm.shaft_length - p["shaft_reserve"]
        # row weights folded into T: J_w = T J, T updated in place each cycle
        wr, wl = p["rcm_weight"], p["roll_length"]
        T = np.zeros((6, 6))
        T[0, 0] = T[1, 1] = wr
        T[2, 0] = T[3, 1] = T[4, 2] = 1.0
        T[5, 5] = wl
        self._T, self._wr, self._wl = T, wr, wl
        self._e = np.zeros(6)
        self._lam0 = p["damping"] ** 2
        self._lams = p["singular_damping"] ** 2
        self._kp = p["posture_gain"] * self.dt
        self._kl_z = p["limit_gain"] * self.dt / self._zone
        self._neg_zone = -self._zone
        L = p["singular_length"]
        self._lscale = np.array([1.0, 1.0, 1.0, L, L, L])[:, None]
        self.manip_home = self._manipulability(self.q_home)
        self._m_slow, self._m_stop = p["manipulability_slow"], p["manipulability_stop"]
        self._s_min = p["min_scale"]
        self._tip_max, self._roll_max = p["max_tip_step"], p["max_roll_step"]

    def _manipulability(self, q) -> float:
        """sqrt(det(Js Js^T)), Js the tip Jacobian with angular rows times ``singular_length``."""
        pin.computeJointJacobians(self.model, self.data, q)
        J = pin.getFrameJacobian(self.model, self.data, self.frame, pin.LOCAL) * self._lscale
        return float(np.sqrt(np.linalg.det(J @ J.T)))

    # ---------------------------------------------------------------- targets
    def target(self, r) -> tuple[np.ndarray, np.ndarray]:
        """(R*, t*) for RCM coordinates r (4,), clamped to ``rcm_limits`` and always to
        ``min_insertion <= insertion <= shaft_length - shaft_reserve`` (m)."""
        r = np.asarray(r, float)
        if self.rcm_limits is not None:
            r = np.minimum(np.maximum(r, self.rcm_limits[:, 0]), self.rcm_limits[:, 1])
        ins = float(r[2])
        if not self._ins_lo <= ins <= self._ins_hi:
            # physical bound, always: the shaft must stay in the trocar (at zero insertion the RCM
            # and tip rows coincide and the task is singular; beyond it the RCM is off the shaft)
            r = r.copy()
            r[2] = min(max(ins, self._ins_lo), self._ins_hi)
        return self.rcm.rotation_translation(r)

    def home_rcm(self) -> np.ndarray:
        """r at q_home: (0, 0, home insertion, 0)."""
        pin.framesForwardKinematics(self.model, self.data, self.q_home)
        return self.rcm.from_pose(self.data.oMf[self.frame])

    # ------------------------------------------------------------------- step
    def step(self, q: np.ndarray, target) -> IKResult:
        """One cycle from q toward ``target``: RCM coordinates r (4,) or a tool pose (pin.SE3)."""
        if isinstance(target, pin.SE3):
            Rt, tt = target.rotation, target.translation
        else:
            Rt, tt = self.target(target)
        return self._step(np.asarray(q, float), Rt, tt)

    @staticmethod
    def _solve(Jw, e, z, mu2):
        """The three shares (dqt, dqr, dqp) of the step for the columns in Jw (6, k): level 1
        (RCM + tip), level 2 (roll), level 3 (posture z); module docstring."""
        J1, j2 = Jw[:5], Jw[5]
        G = Jw @ Jw.T                      # J1 J1^T, J1 j2^T and j2 j2^T in one product
        A = G[:5, :5] + mu2 * _EYE5
        B = np.empty((5, 3))
        B[:, 0] = e[:5]
        B[:, 1] = G[:5, 5]
        B[:, 2] = J1 @ z
        _, X, info = lapack.dposv(A, B)
        if info != 0:  # not positive definite in floating point (rank loss after clamping joints)
            A.flat[::6] += 1e-9 * (1.0 + A.trace())
            X = np.linalg.lstsq(A, B, rcond=None)[0]
        JX = J1.T @ X
        jt = j2 - JX[:, 1]                 # N1 j2^T
        n1z = z - JX[:, 2]                 # N1 z
        g = G[5, :5] @ X                   # j2 J1^T X
        den = float(jt @ jt) + mu2
        dqr = jt * ((e[5] - g[0]) / den)   # j2 dqt = g[0]
        dqp = n1z - jt * ((float(j2 @ z) - g[2]) / den)
        return JX[:, 0], dqr, dqp

    @staticmethod
    def _fit(base, add, vs) -> float:
        """Largest s in [0, 1] with |base + s add| <= vs, for |base| <= vs: per joint
        (vs - sign(add) base) / |add| >= 0 where add != 0."""
        a = np.abs(add)
        big = a > 1e-300
        if not big.any():
            return 1.0
        m = float(((vs[big] - np.sign(add[big]) * base[big]) / a[big]).min())
        return 1.0 if m >= 1.0 else max(0.0, m)

    def _step(self, q, Rt, tt) -> IKResult:
        m, d, f = self.model, self.data, self.frame
        pin.computeJointJacobians(m, d, q)                 # forward kinematics included
        M = pin.updateFramePlacement(m, d, f)
        R, t = M.rotation, M.translation
        J = pin.getFrameJacobian(m, d, f, pin.LOCAL)
        RT = R.T
        w = RT @ (self.trocar - t)                          # trocar in the tool frame
        ep = RT @ (tt - t)                                  # tip error in the tool frame
        Mr = RT @ Rt
        eroll = math.atan2(Mr[1, 0] - Mr[0, 1], Mr[0, 0] + Mr[1, 1])
        wx, wy, wz = w.tolist()
        rcm_err = math.hypot(wx, wy)
        tip_err = math.sqrt(ep @ ep)

        # singularity measure: the arm's own tip Jacobian, angular rows times a length
        Js = J * self._lscale
        c, info = lapack.dpotrf(Js @ Js.T)
        # sqrt(det(Js Js^T)) relative to home; a failed factorisation means (numerically) singular
        manip = (c[0, 0] * c[1, 1] * c[2, 2] * c[3, 3] * c[4, 4] * c[5, 5] / self.manip_home
                 if info == 0 else 0.0)
        if manip >= self._m_slow:
            scale, mu2 = 1.0, self._lam0
        else:
            a = min(1.0, (self._m_slow - manip) / (self._m_slow - self._m_stop))
            scale = 1.0 - a * (1.0 - self._s_min)
            mu2 = self._lam0 + self._lams * a * a

        T, wr = self._T, self._wr
        T[0, 4], T[0, 5] = wr * wz, -wr * wy
        T[1, 3], T[1, 5] = -wr * wz, wr * wx
        Jw = T @ J
        e = self._e
        e[0], e[1] = wr * wx, wr * wy
        e[2:5] = ep * (scale * (min(1.0, self._tip_max / tip_err) if tip_err > 0.0 else 1.0))
        e[5] = self._wl * scale * max(-self._roll_max, min(self._roll_max, eroll))

        # step box (position soft box and velocity), and the nullspace posture / limit push
        pl = self.q_lo - q
        ph = self.q_hi - q
        vs = self.v_step
        z = self._kp * (self.q_home - q)
        if (pl > self._neg_zone).any() or (ph < self._zone).any():
            z += self._kl_z * (np.maximum(0.0, pl + self._zone) - np.maximum(0.0, self._zone - ph))

        dqt, dqr, dqp = self._solve(Jw, e, z, mu2)
        dq = dqt + dqr
        dq += dqp
        # the step box of both limits (lo > 0 or hi < 0 only if q started outside the soft box)
        hi = np.minimum(ph, vs)
        lo = np.maximum(pl, -vs)
        limited = bool((dq > hi).any() or (dq < lo).any())
        if limited:
            dq = self._limit(Jw, e, z, mu2, dqt, dqr, dqp, pl, ph, vs)
            # 3. guarantee: clip to the box (a no-op unless q started outside the soft box)
            np.maximum(hi, -vs, out=hi)
            np.minimum(np.maximum(dq, np.minimum(lo, hi), out=dq), hi, out=dq)
        return IKResult(q + dq, dq, rcm_err, tip_err, scale, limited, manip, abs(eroll))

    def _combine(self, dqt, dqr, dqp, vs):
        """Velocity limit, lowest priority first: the largest share of posture, then of roll,
        that fits |dq| <= vs; a too fast RCM + tip share is scaled by one factor (direction
        kept) and the other two are dropped."""
        r1 = (np.abs(dqt) / vs).max()
        if r1 > 1.0:
            return dqt / r1
        dq = dqt + self._fit(dqt, dqr, vs) * dqr
        dq += self._fit(dq, dqp, vs) * dqp
        return dq

    def _limit(self, Jw, e, z, mu2, dqt, dqr, dqp, pl, ph, vs):
        """Velocity (``_combine``) then position: joints whose combined step would cross their
        bound are fixed there (a forced part of level 1) and the three levels re-solved with
        the others; repeated until none crosses (at most nq passes)."""
        fixed = np.zeros(self.nq, bool)
        held = np.zeros(self.nq)
        dq = self._combine(dqt, dqr, dqp, vs)
        for _ in range(self.nq):
            over, under = dq > ph, dq < pl
            viol = (over | under) & ~fixed
            if not viol.any():
                break
            held[over & ~fixed] = ph[over & ~fixed]
            held[under & ~fixed] = pl[under & ~fixed]
            fixed |= viol
            free = ~fixed
            if not free.any():
                return held.copy()
            a, b, c = self._solve(Jw[:, free], e - Jw[:, fixed] @ held[fixed], z[free], mu2)
            dqt, dqr, dqp = held.copy(), np.zeros(self.nq), np.zeros(self.nq)
            dqt[free], dqr[free], dqp[free] = a, b, c
            dq = self._combine(dqt, dqr, dqp, vs)
        return dq

    # ------------------------------------------------------------------ batch
    def run(self, q0: np.ndarray, targets) -> IKRun:
        """Apply ``step`` to each target in turn from q0 (targets (n, 4) r, or a list of SE3)."""
        n = len(targets)
        Q, DQ = np.empty((n, self.nq)), np.empty((n, self.nq))
        er, et, sc, cd, ro = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
        lim = np.zeros(n, bool)
        q = np.asarray(q0, float).copy()
        for i in range(n):
            res = self.step(q, targets[i])
            q = res.q
            Q[i], DQ[i] = res.q, res.dq
            er[i], et[i], sc[i], lim[i], cd[i], ro[i] = (res.rcm_error, res.tip_error, res.scale,
                                                         res.limited, res.manipulability,
                                                         res.roll_error)
        return IKRun(Q, DQ, er, et, sc, lim, cd, ro)

"""RCM coordinates r = (pan, tilt, insertion, roll) of a shaft through a trocar c.

With R_ref the reference tool orientation (normally the home tip orientation; its z axis d0 is
the home shaft direction, pointing into the patient) and e_z the world vertical:

    R(r) = Rz(pan) . Ru(tilt) . R_ref . Rz(roll),   u = (d0 x e_z) / |d0 x e_z|
    t(r) = c + insertion * R(r) e_z                  (the tip; R(r) e_z is the shaft direction)

pan (rad) turns the shaft about the world vertical through the trocar; tilt (rad) turns it about
the horizontal axis u perpendicular to the home shaft, + takes the shaft further from vertical;
insertion (m) is the depth of the tip beyond the trocar along the shaft; roll (rad) turns the
instrument about its own axis. r = 0 is the reference pose (home at ``insertion = 0``; the home
tip itself is r = (0, 0, home_insertion, 0)).

Singularity: with beta the shaft's angle from straight down, pan and tilt are the azimuth and
polar angle of the shaft relative to home, ``beta = beta0 + tilt``. ``rcm_to_pose`` is smooth
everywhere, but at a vertical shaft (beta = 0, i.e. tilt = -beta0) pan and roll turn about the
same axis and ``pose_to_rcm`` is singular. The home direction sits beta0 (35 deg in the shipped
scene) away from it, and the scene's tilt limits keep 10 deg clear.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import RobotError

_EZ = np.array([0.0, 0.0, 1.0])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class RcmFrame:
    """The trocar c (3,) m and the reference orientation R_ref (3, 3); precomputes u and beta0."""

    trocar: np.ndarray
    ref: np.ndarray

    def __post_init__(self):
        ref = self.ref.rotation if isinstance(self.ref, pin.SE3) else np.asarray(self.ref, float)
        object.__setattr__(self, "ref", ref.copy())
        object.__setattr__(self, "trocar", np.asarray(self.trocar, float).copy())
        d0 = ref[:, 2]
        u = np.cross(d0, _EZ)
        n = np.linalg.norm(u)
        if n < math.sin(math.radians(5.0)):
            raise RobotError("RCM reference shaft is within 5 deg of vertical: pan/tilt are singular "
                             "there; tilt home_direction in robots/scene.toml")
        u /= n
        K = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
        object.__setattr__(self, "_K", K)
        object.__setattr__(self, "_K2", K @ K)
        object.__setattr__(self, "_u", u)
        # for pose_floats: Ru(tilt) R_ref = R_ref + sin(tilt) K R_ref + (1 - cos(tilt)) K^2 R_ref
        object.__setattr__(self, "_flat", tuple(zip(ref.ravel().tolist(), (K @ ref).ravel().tolist(),
                                                    (K @ K @ ref).ravel().tolist())))
        object.__setattr__(self, "_c", tuple(self.trocar.tolist()))
        object.__setattr__(self, "beta0", math.acos(max(-1.0, min(1.0, -d0[2]))))
        object.__setattr__(self, "psi0", math.atan2(d0[1], d0[0]))

    def ru(self, tilt: float) -> np.ndarray:
        """Rotation by ``tilt`` about u (Rodrigues)."""
        return np.eye(3) + math.sin(tilt) * self._K + (1.0 - math.cos(tilt)) * self._K2

    def pose_floats(self, pan: float, tilt: float, insertion: float, roll: float):
        """(R, t) of the tool tip as plain floats: R row-major (9,), t (3,). The same rotation as
        Rz(pan) Ru(tilt) R_ref Rz(roll) (:meth:`pose_matrices`, the reference form), written out
        on scalars because at 1 kHz three 3x3 products of tiny NumPy arrays cost more than the
        arithmetic (docs/benchmarks.md); unrolled (no list) since it runs four times a cycle:

            X = R_ref + sin(tilt) K R_ref + (1 - cos(tilt)) K^2 R_ref     (= Ru(tilt) R_ref)
            Y = Rz(pan) X,   R = Y Rz(roll),   t = c + insertion R e_z       (m)"""
        st, vt = math.sin(tilt), 1.0 - math.cos(tilt)
        (a0, b0, c0), (a1, b1, c1), (a2, b2, c2), (a3, b3, c3), (a4, b4, c4), (a5, b5, c5), \
            (a6, b6, c6), (a7, b7, c7), (a8, b8, c8) = self._flat
        x0, x1, x2 = a0 + st * b0 + vt * c0, a1 + st * b1 + vt * c1, a2 + st * b2 + vt * c2
        x3, x4, x5 = a3 + st * b3 + vt * c3, a4 + st * b4 + vt * c4, a5 + st * b5 + vt * c5
        y6, y7, y8 = a6 + st * b6 + vt * c6, a7 + st * b7 + vt * c7, a8 + st * b8 + vt * c8
        cp, sp = math.cos(pan), math.sin(pan)
        y0, y1, y2 = cp * x0 - sp * x3, cp * x1 - sp * x4, cp * x2 - sp * x5
        y3, y4, y5 = sp * x0 + cp * x3, sp * x1 + cp * x4, sp * x2 + cp * x5
        cr, sr = math.cos(roll), math.sin(roll)                       # Rz(roll) on the right
        R = (y0 * cr + y1 * sr, y1 * cr - y0 * sr, y2,
             y3 * cr + y4 * sr, y4 * cr - y3 * sr, y5,
             y6 * cr + y7 * sr, y7 * cr - y6 * sr, y8)
        c = self._c
        return R, (c[0] + insertion * y2, c[1] + insertion * y5, c[2] + insertion * y8)

    def pose_matrices(self, r) -> tuple[np.ndarray, np.ndarray]:
        """Reference form of :meth:`pose_floats`: (R (3, 3), t (3,)) by matrix products."""
        pan, tilt, ins, roll = (float(v) for v in r)
        R = _rz(pan) @ self.ru(tilt) @ self.ref @ _rz(roll)
        return R, self.trocar + ins * R[:, 2]

    def rotation_translation(self, r) -> tuple[np.ndarray, np.ndarray]:
        """(R, t) of the tool tip for r (4,), as arrays (no SE3 allocation)."""
        pan, tilt, ins, roll = (float(v) for v in r)
        R, t = self.pose_floats(pan, tilt, ins, roll)
        return np.array(R).reshape(3, 3), np.array(t)

    def to_pose(self, r) -> pin.SE3:
        R, t = self.rotation_translation(r)
        return pin.SE3(R, t)

    def from_pose(self, pose: pin.SE3 | tuple) -> np.ndarray:
        """r (4,) of a tool pose; the tip is projected on the shaft line (insertion = (t - c).d)."""
        R, t = (pose.rotation, pose.translation) if isinstance(pose, pin.SE3) else pose
        d = R[:, 2]
        beta = math.acos(max(-1.0, min(1.0, -d[2])))
        psi = math.atan2(d[1], d[0])
        pan = _wrap(psi - self.psi0)
        tilt = beta - self.beta0
        Mr = self.ref.T @ self.ru(-tilt) @ _rz(-pan) @ R
        roll = math.atan2(Mr[1, 0], Mr[0, 0])
        return np.array([pan, tilt, float((t - self.trocar) @ d), roll])


def rcm_to_pose(trocar, r, ref) -> pin.SE3:
    """Tool tip pose (world) implied by r = (pan, tilt, insertion, roll) about ``trocar``.

    ``ref`` is the reference orientation (3x3 or pin.SE3), normally the home tip orientation.
    """
    return RcmFrame(trocar, ref).to_pose(r)


def pose_to_rcm(trocar, pose, ref) -> np.ndarray:
    """Inverse of ``rcm_to_pose`` for poses whose shaft passes through the trocar (4,)."""
    return RcmFrame(trocar, ref).from_pose(pose)

"""FootInterface: the 4-DOF foot interface of Huang et al. 2020 as one object (sections III-IV).

Pose D = (x, y, phi, theta): m, m, rad, rad; x+ right, y+ forward, phi+ CCW from above (LT),
theta+ toe up (TU). Readings f (8,): N, load cells 1-6 (compression springs, pretension
included) then 7 (sole / toe-up module) and 8 (heel / toe-down module).

Spring model (eq. (7)), springs mounted outside the base so that each guide pulls the MF towards
A_i: the spring is compressed further when the guide lengthens, reading
f_ci = f_0i + k_i (L_i - L_0i); it bottoms out at L_i - L_0i = travel (home -> fully compressed,
2 cm), after which the load cell reads the rigid contact force on top (isometric mode).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ForceError, KinematicsError
from ..paths import robot_file
from . import kinematics as kin
from . import statics
from .config import DeviceConfig
from .fast import ModesScratch, SingleSample, fk_message, fk_tolerance
from .modes import ModeState, mode_state
from .pitch import pitch_angle, pitch_forces
from .saturation import project_to_reachable

_REACH_TOL = 1e-9  # m: a pose counts as reachable up to this spring over-compression


def _finite(a: np.ndarray, what: str, exc) -> None:
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise exc(f"{what}: non-finite value at index {tuple(int(i) for i in bad)}; pass finite numbers")



class FootInterface:
    """Kinematics, statics and simulated load-cell readings of the foot interface.

    Public attributes (SI): base_points, mobile_points (6, 2) m; home_lengths (6,) m;
    max_lengths (6,) m (springs bottomed); home_forces (8,) N (f_0: 5.6 N x 6, then 0, 0);
    bottom_forces (6,) N; workspace (4,) per-DOF half-ranges (x, y m; phi, theta rad).
    """

    def __init__(self, config: DeviceConfig):
        self.config = cfg = config
        self.base_points = cfg.base_points
        self.mobile_points = cfg.mobile_points
        self.home_lengths = kin.inverse_kinematics(cfg.base_points, cfg.mobile_points, np.zeros(3))
        self.max_lengths = self.home_lengths + cfg.travel
        self.min_lengths = self.home_lengths - cfg.s0  # spring at free length (slack below)
        self.home_forces = np.concatenate([cfg.pretension, [0.0, 0.0]])
        self.bottom_forces = cfg.pretension + cfg.k * cfg.travel
        self.workspace = cfg.workspace
        self.layout = kin.SymmetricLayout.detect(cfg.base_points, cfg.mobile_points)
        for a in (self.home_lengths, self.max_lengths, self.min_lengths, self.home_forces, self.bottom_forces):
            a.setflags(write=False)
        self._single = SingleSample(self)  # float-only path of pose_from_forces / modes (fast.py)

    @classmethod
    def default(cls) -> "FootInterface":
        """The paper's prototype, robots/foot_interface.toml."""
        return cls.from_toml(robot_file("foot_interface.toml"))

    @classmethod
    def from_toml(cls, path: str | Path) -> "FootInterface":
        return cls(DeviceConfig.from_toml(path))

    def __repr__(self) -> str:
        return f"FootInterface({self.config.source!r})"

    # ---------------------------------------------------------------- kinematics
    def inverse_kinematics(self, x: float, y: float, phi: float) -> np.ndarray:
        """Guide lengths L_i (6,) m for pose (x, y, phi), eqs. (3)-(4)."""
        return self.inverse_kinematics_batch(np.array([[x, y, phi]], dtype=float))[0]

    def inverse_kinematics_batch(self, X: np.ndarray) -> np.ndarray:
        """(n, 3) poses -> (n, 6) guide lengths, m."""
        X = self._poses(X, 3, KinematicsError)
        return kin.inverse_kinematics(self.base_points, self.mobile_points, X)

    def forward_kinematics(self, lengths, method: str = "auto") -> tuple[float, float, float]:
        """(x, y, phi) from six guide lengths (m).

        method "closed": closed form for the symmetric layout (eq. (5) analogue, docs/device.md);
        "numerical": Gauss-Newton least squares on the six eqs. (4); "auto": closed form refined
        by Gauss-Newton whenever the six equations are not met to 1e-12 m (inconsistent lengths,
        e.g. noise), numerical alone for a non-symmetric geometry. Raises KinematicsError when no
        pose matches the lengths within fk_residual_tolerance.
        """
        L = np.asarray(lengths, dtype=float)
        if L.shape != (6,):
            raise KinematicsError(f"forward_kinematics: expected 6 guide lengths, got shape {L.shape}")
        return tuple(float(v) for v in self.forward_kinematics_batch(L[None], method)[0])

    def forward_kinematics_batch(self, lengths: np.ndarray, method: str = "auto") -> np.ndarray:
        """(n, 6) guide lengths (m) -> (n, 3) poses; see forward_kinematics."""
        L = np.asarray(lengths, dtype=float)
        if L.ndim != 2 or L.shape[1] != 6:
            raise KinematicsError(f"forward_kinematics: expected lengths of shape (n, 6), got {L.shape}")
        _finite(L, "forward_kinematics lengths", KinematicsError)
        if np.any(L <= 0):
            raise KinematicsError("forward_kinematics: guide lengths must be > 0 m")
        if method not in ("auto", "closed", "numerical"):
            raise KinematicsError(f"forward_kinematics: unknown method {method!r} (auto, closed, numerical)")
        if method == "closed" and self.layout is None:
            raise KinematicsError(
                f"forward_kinematics: no closed form for the non-symmetric geometry of {self.config.source}; "
                "use method='numerical'"
            )
        bp, mp = self.base_points, self.mobile_points
        if method == "numerical":
            X, res = kin.forward_numerical(bp, mp, L)
        elif self.layout is not None:
            X = kin.forward_closed(self.layout, L)
            res = np.max(np.abs(kin.inverse_kinematics(bp, mp, X) - L), axis=1)
            if method == "auto":
                bad = res > 1e-12
                if np.any(bad):
                    X[bad], res[bad] = kin.forward_numerical(bp, mp, L[bad], X[bad])
        else:
            X, res = kin.forward_numerical(bp, mp, L)
        tol = fk_tolerance(self.config, np.max(np.abs(L - self.home_lengths), axis=1))
        bad = (res > tol) | (np.abs(X[:, 2]) >= np.pi / 2)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise KinematicsError(fk_message(i, res[i], tol[i]))
        return X

    def spring_deflections(self, x: float, y: float, phi: float) -> np.ndarray:
        """L_i - L_0i (6,) m: > 0 compresses spring i further, = travel bottoms it out."""
        return self.inverse_kinematics(x, y, phi) - self.home_lengths

    def reachable(self, x: float, y: float, phi: float, theta: float = 0.0) -> bool:
        """Whether the device can take this pose (no spring past solid, pitch within the stop)."""
        return bool(self._reachable(np.array([[x, y, phi, theta]], dtype=float))[0])

    def _reachable(self, P: np.ndarray) -> np.ndarray:
        L = kin.inverse_kinematics(self.base_points, self.mobile_points, P[:, :3])
        ok = np.all(L <= self.max_lengths + _REACH_TOL, axis=1) & np.all(L >= self.min_lengths - _REACH_TOL, axis=1)
        return ok & (np.abs(P[:, 3]) <= self.config.theta_stop + 1e-12)

    # ---------------------------------------------------------------- simulated readings
    def forces_from_pose(self, x: float, y: float, phi: float, theta: float = 0.0) -> np.ndarray:
        """Raw readings (8,) N for a reachable pose: f_ci = f_0i + k_i (L_i - L_0i), pitch eq. (10).

        Raises KinematicsError outside the reachable workspace (use forces_from_intent there).
        """
        return self.forces_from_pose_batch(np.array([[x, y, phi, theta]], dtype=float))[0]

    def forces_from_pose_batch(self, poses: np.ndarray) -> np.ndarray:
        """(n, 4) reachable poses -> (n, 8) readings, N."""
        P = self._poses(poses, 4, KinematicsError)
        ok = self._reachable(P)
        if not np.all(ok):
            i = int(np.flatnonzero(~ok)[0])
            x, y, phi, th = P[i]
            raise KinematicsError(
                f"forces_from_pose: pose {i} (x={x * 100:.3g} cm, y={y * 100:.3g} cm, phi={np.degrees(phi):.3g} deg, "
                f"theta={np.degrees(th):.3g} deg) is outside the workspace (a spring past solid length or "
                "pitch past its stop); use forces_from_intent for targets beyond the boundary"
            )
        L = kin.inverse_kinematics(self.base_points, self.mobile_points, P[:, :3])
        return self._readings(L, np.zeros((len(P), 6)), P[:, 3], np.zeros(len(P)))

    def _readings(self, L, lam, theta, extra_torque) -> np.ndarray:
        cfg = self.config
        dL = np.clip(L - self.home_lengths, -cfg.s0, cfg.travel)
        out = np.empty((L.shape[0], 8))
        out[:, :6] = cfg.pretension + cfg.k * dL + lam
        out[:, 6:] = pitch_forces(theta, extra_torque, cfg.levers, cfg.k_pitch)
        return out

    def _push(self, push_stiffness) -> np.ndarray:
        cfg = self.config
        if push_stiffness is None:
            push_stiffness = cfg.push_stiffness
        w = np.asarray(push_stiffness, dtype=float)
        if w.ndim == 0:
            r2 = cfg.push_radius**2
            w = np.array([w, w, w * r2, w * r2])
        if w.shape != (4,) or not np.all(np.isfinite(w)) or np.any(w <= 0):
            raise KinematicsError(
                "push_stiffness: one positive number (N/m) or four (N/m, N/m, N m/rad, N m/rad)"
            )
        return w

    def saturate(self, x: float, y: float, phi: float, theta: float = 0.0, push_stiffness=None) -> np.ndarray:
        """The pose (4,) the device takes when the foot aims at (x, y, phi, theta); see saturate_batch."""
        return self.saturate_batch(np.array([[x, y, phi, theta]], dtype=float), push_stiffness)[0]

    def saturate_batch(self, poses: np.ndarray, push_stiffness=None) -> np.ndarray:
        """(n, 4) intended poses -> (n, 4) device poses (equal inside the workspace)."""
        return self._intent(poses, push_stiffness)[0]

    def _intent(self, poses, push_stiffness):
        P = self._poses(poses, 4, KinematicsError)
        w = self._push(push_stiffness)
        s, lam = project_to_reachable(self.base_points, self.mobile_points, self.max_lengths, P[:, :3], w[:3])
        stop = self.config.theta_stop
        th = np.clip(P[:, 3], -stop, stop)
        sat = np.column_stack([s, th])
        return sat, lam, w[3] * (P[:, 3] - th)

    def forces_from_intent(self, x: float, y: float, phi: float, theta: float = 0.0, push_stiffness=None) -> np.ndarray:
        """Readings (8,) N when the foot aims at a pose that may lie beyond the boundary.

        The device pose saturates (saturate_batch; pitch at its stop), and the excess effort
        push_stiffness x overshoot is carried by the bottomed springs' / pitch module's load
        cells (docs/device.md, "Intent beyond the boundary"). push_stiffness: N/m (rotations
        use push_stiffness * push_radius^2) or 4 values; default from the TOML [intent].
        """
        return self.forces_from_intent_batch(np.array([[x, y, phi, theta]], dtype=float), push_stiffness)[0]

    def forces_from_intent_batch(self, poses: np.ndarray, push_stiffness=None) -> np.ndarray:
        """(n, 4) intended poses -> (n, 8) readings, N (vectorised; identical to the loop)."""
        sat, lam, extra = self._intent(poses, push_stiffness)
        L = kin.inverse_kinematics(self.base_points, self.mobile_points, sat[:, :3])
        return self._readings(L, lam, sat[:, 3], extra)

    # ---------------------------------------------------------------- readings -> pose
    def check_forces(self, forces) -> np.ndarray:
        """Validate readings (8,) or (n, 8): finite, >= -force_tolerance, <= max_force."""
        F = np.asarray(forces, dtype=float)
        if F.ndim not in (1, 2) or F.shape[-1] != 8:
            raise ForceError(f"forces: expected 8 load-cell readings (shape (8,) or (n, 8)), got shape {F.shape}")
        _finite(F, "forces", ForceError)
        cfg = self.config
        if np.any(F < -cfg.force_tolerance):
            idx = tuple(int(i) for i in np.argwhere(F < -cfg.force_tolerance)[0])
            raise ForceError(
                f"forces: reading {F[idx]:.3g} N at {idx} is below -{cfg.force_tolerance} N (load cells only "
                "see compression); check the wiring/sign or tare"
            )
        if np.any(np.abs(F) > cfg.max_force):
            idx = tuple(int(i) for i in np.argwhere(np.abs(F) > cfg.max_force)[0])
            raise ForceError(
                f"forces: reading {F[idx]:.3g} N at {idx} exceeds {cfg.max_force} N (absurd for the 111 N "
                "LW1025-25 cells); check units (N, not raw counts or mN)"
            )
        return F

    def lengths_from_forces(self, forces: np.ndarray) -> np.ndarray:
        """Hooke, eq. (7): L_i = L_0i + (f_ci - f_0i)/k_i, clipped to [free, solid] (n, 6) m.

        A reading above the bottom force is an isometric contact force: the length stays solid.
        """
        F = np.atleast_2d(forces)
        cfg = self.config
        dL = np.clip((F[:, :6] - cfg.pretension) / cfg.k, -cfg.s0, cfg.travel)
        return self.home_lengths + dL

    def pose_from_forces(self, forces, out: np.ndarray | None = None) -> np.ndarray:
        """(x, y, phi, theta) (4,) m, rad from readings (8,): Hooke (7) + FK + pitch (8)-(10).

        Single-sample path in Python floats (fast.py, ~us per call); equals the
        pose_from_forces_batch row to ~1 ulp. out: optional (4,) float64 array to write into.
        """
        return self._single.pose_from_forces(forces, out)

    def pose_from_forces_batch(self, forces) -> np.ndarray:
        """(n, 8) readings -> (n, 4) poses; identical to the loop over pose_from_forces."""
        F = self.check_forces(forces)
        if F.ndim != 2:
            raise ForceError(f"pose_from_forces_batch: expected shape (n, 8), got {F.shape}")
        cfg = self.config
        out = np.empty((F.shape[0], 4))
        if F.shape[0]:
            out[:, :3] = self.forward_kinematics_batch(self.lengths_from_forces(F))
        out[:, 3] = pitch_angle(F[:, 6], F[:, 7], cfg.levers, cfg.k_pitch, cfg.theta_stop)
        return out

    def modes(self, forces, out: ModesScratch | None = None, pose: bool = True) -> ModeState:
        """Elastic/isometric state per DOF from readings (8,) (see footteleop.device.modes).

        Single-sample path in Python floats (fast.py); equals the modes_batch row (flags exactly,
        pose/excess to ~1 ulp). out: a ModesScratch to overwrite instead of allocating four arrays.
        pose=False: the control loop's form, which skips the forward kinematics while no spring
        is bottomed (``.pose`` NaN then; flags and excess unchanged).
        """
        return self._single.modes(forces, out, pose)

    def modes_batch(self, forces) -> ModeState:
        """(n, 8) readings -> ModeState with (n, 4) arrays; row i equals modes(forces[i])."""
        F = self.check_forces(forces)
        if F.ndim != 2:
            raise ForceError(f"modes_batch: expected shape (n, 8), got {F.shape}")
        return mode_state(self.config, F, self.pose_from_forces_batch(F))

    # ---------------------------------------------------------------- statics
    def structure_matrix(self, x: float, y: float, phi: float) -> np.ndarray:
        """J (3, 6) at the pose, eq. (11); W_R = J f_c (sign convention: docs/device.md)."""
        X = self._poses(np.array([[x, y, phi]], dtype=float), 3, KinematicsError)
        return statics.structure_matrix(self.base_points, self.mobile_points, X)[0]

    def structure_matrix_4dof(self, x: float, y: float, phi: float, theta: float = 0.0) -> np.ndarray:
        """J_s (4, 8) = blockdiag(J, [b7, -b8]), eq. (13)."""
        P = self._poses(np.array([[x, y, phi, theta]], dtype=float), 4, KinematicsError)
        return statics.structure_matrix_4dof(self.base_points, self.mobile_points, self.config.levers, P)[0]

    def wrench(self, x: float, y: float, phi: float, theta: float = 0.0, forces=None) -> np.ndarray:
        """W = J_s f (4,): F_x, F_y (N), M_z, M_x (N m) the foot exerts to hold the pose.

        forces: readings (8,), default forces_from_pose(pose). Equals the gradient of
        elastic_energy in the elastic region.
        """
        f = self.forces_from_pose(x, y, phi, theta) if forces is None else self.check_forces(forces)
        return self.structure_matrix_4dof(x, y, phi, theta) @ f

    def stiffness(self, x: float, y: float, phi: float, theta: float = 0.0) -> np.ndarray:
        """K_s (4, 4) = blockdiag(J C J^T + (dJ/dX) f_c, K_p), eq. (12)-(13), at a reachable pose.

        K_p is k7 for theta > 0, k8 for theta < 0 (the mean at theta = 0, where it is one-sided).
        """
        f = self.forces_from_pose(x, y, phi, theta)
        cfg = self.config
        K = np.zeros((4, 4))
        K[:3, :3] = statics.planar_stiffness(self.base_points, self.mobile_points, cfg.k, np.array([x, y, phi]), f[:6])
        kp = cfg.k_pitch
        K[3, 3] = kp[0] if theta > 0 else kp[1] if theta < 0 else 0.5 * (kp[0] + kp[1])
        return K

    def elastic_energy(self, x, y, phi, theta=0.0) -> np.ndarray:
        """Elastic energy (J) relative to home, broadcast over array inputs; +inf past solid."""
        x, y, phi, theta = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (x, y, phi, theta)))
        X = np.stack([x, y, phi], axis=-1)
        L = kin.inverse_kinematics(self.base_points, self.mobile_points, X)
        cfg = self.config
        e = statics.spring_energy(cfg.k, cfg.s0, cfg.travel, L, self.home_lengths)
        e = e + statics.pitch_energy(cfg.k_pitch, theta)
        return np.where(np.abs(theta) > cfg.theta_stop + 1e-12, np.inf, e)

    # ---------------------------------------------------------------- helpers
    @staticmethod
    def _poses(P, ncol: int, exc) -> np.ndarray:
        P = np.asarray(P, dtype=float)
        if P.ndim != 2 or P.shape[1] != ncol:
            raise exc(f"poses: expected shape (n, {ncol}), got {P.shape}")
        _finite(P, "pose", exc)
        return P

"""One manufactured foot-interface unit: the nominal device within tolerances, and its load cells.

The decoders only know the nominal ``FootInterface.default()``; the generator builds the readings
from this unit's own physics (``UnitParams``, recorded in the file header as generator
parameters, never read by a decoder):

1. device: the nominal DeviceConfig with per-spring stiffness k_i (1 + dk_i) (pretension
   k_i (1 + dk_i) s_0, which the zeroing of step 3 hides), hinge points A_i + dA_i, B_i + dB_i
   (attachment geometry), torsion stiffness k_7,8 (1 + dkp) and levers b_7,8 + db; the foot's
   aimed pose -> device pose and contact forces (``forces_from_intent_batch``, push stiffness
   the subject's leg stiffness);
2. guide friction: each spring's reading carries a Coulomb friction of its guide,
   f_i += mu_i z_i, z_i a play (backlash) operator on its deflection with transition width
   ``friction_width`` m (hysteresis: the reading after an outward move stays mu_i above the
   reading after the return); the pitch bearing likewise adds mu_p z_theta to the torque;
3. cells: y = f_0,nom + G (I + X) (f - f_0) + o, per-cell gain G = diag(1 + g_i), cross-talk X
   (off-diagonal) on the loads beyond the unit's home forces f_0: the unit is zeroed at assembly
   with the MF at home, so that its cells read the nominal f_0,nom (5.6 N x 6, 0, 0) there, up
   to a residual offset o_i (the unloaded one-way pitch modules rest lightly on cells 7, 8:
   o_7,8 > 0); plus white noise ``noise_n`` and slow drift (random walk, ``drift_n`` N/sqrt(s)).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace

import numpy as np

from ...device import FootInterface
from ...device import kinematics as kin
from ...device.pitch import pitch_forces


@dataclass
class UnitParams:
    """Tolerances of one unit (relative, m, N, N m); zeros = the nominal device."""

    dk: list = field(default_factory=lambda: [0.0] * 6)
    d_base: list = field(default_factory=lambda: [[0.0, 0.0]] * 6)
    d_mobile: list = field(default_factory=lambda: [[0.0, 0.0]] * 6)
    dk_pitch: list = field(default_factory=lambda: [0.0, 0.0])
    d_lever: list = field(default_factory=lambda: [0.0, 0.0])
    gain: list = field(default_factory=lambda: [0.0] * 8)
    offset: list = field(default_factory=lambda: [0.0] * 8)
    crosstalk: list = field(default_factory=lambda: np.zeros((8, 8)).tolist())
    friction_n: list = field(default_factory=lambda: [0.0] * 6)
    friction_pitch_nm: float = 0.0
    friction_width: float = 2e-4
    noise_n: float = 0.0
    drift_n: float = 0.0

    def to_dict(self) -> dict:
        return asdict(self)


def play(u: np.ndarray, width: float) -> np.ndarray:
    """Play operator per column: z in [-1, 1] follows the motion of u (n, k) over ``width``."""
    z = np.zeros_like(u)
    zk = np.zeros(u.shape[1])
    du = np.diff(u, axis=0, prepend=u[:1]) / width
    for i in range(u.shape[0]):
        zk = np.clip(zk + du[i], -1.0, 1.0)
        z[i] = zk
    return z


class Unit:
    """The unit's true physics: ``readings(aim (n, 4), push_stiffness, rng, fs) -> (n, 8) N``."""

    def __init__(self, p: UnitParams, nominal: FootInterface | None = None):
        self.p = p
        nom = nominal or FootInterface.default()
        c = nom.config
        dk = np.asarray(p.dk, float)
        k = c.k * (1.0 + dk)
        cfg = replace(
            c,
            base_points=c.base_points + np.asarray(p.d_base, float),
            mobile_points=c.mobile_points + np.asarray(p.d_mobile, float),
            k=k,
            pretension=c.pretension * (1.0 + dk),
            k_pitch=tuple(float(v) for v in np.asarray(c.k_pitch) * (1.0 + np.asarray(p.dk_pitch))),
            levers=tuple(float(v) for v in np.asarray(c.levers) + np.asarray(p.d_lever)),
            source=f"{c.source} (unit within tolerance)",
        )
        self.device = FootInterface(cfg)
        self.nominal_home = nom.home_forces.copy()   # what the zeroing at assembly sets home to
        self.cells = np.diag(1.0 + np.asarray(p.gain, float)) @ (np.eye(8) + np.asarray(p.crosstalk, float))  # G (I + X)

    def true_forces(self, aim: np.ndarray, push_stiffness=None) -> np.ndarray:
        """Forces (n, 8) N in the unit's springs and pitch modules, guide friction included."""
        dev, p, cfg = self.device, self.p, self.device.config
        sat, lam, extra = dev._intent(np.asarray(aim, float), push_stiffness)
        L = kin.inverse_kinematics(dev.base_points, dev.mobile_points, sat[:, :3])
        F = dev._readings(L, lam, sat[:, 3], extra)
        if np.any(p.friction_n):
            F[:, :6] += np.asarray(p.friction_n) * play(L - dev.home_lengths, p.friction_width)
        if p.friction_pitch_nm:
            zt = play(sat[:, 3:4], p.friction_width / 0.1)[:, 0]
            F[:, 6:] = pitch_forces(sat[:, 3], extra + p.friction_pitch_nm * zt, cfg.levers, cfg.k_pitch)
        return F

    def readings(self, aim: np.ndarray, rng: np.random.Generator, fs: float,
                 push_stiffness=None) -> np.ndarray:
        """Load-cell readings (n, 8) N: cells (gain, cross-talk, offset) + noise + drift."""
        F = (self.true_forces(aim, push_stiffness) - self.device.home_forces) @ self.cells.T
        F = F + self.nominal_home + np.asarray(self.p.offset)
        n = F.shape[0]
        drift = np.cumsum(self.p.drift_n * np.sqrt(1.0 / fs) * rng.standard_normal((n, 8)), axis=0)
        return F + drift + self.p.noise_n * rng.standard_normal((n, 8))

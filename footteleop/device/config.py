"""Device parameters: the TOML in robots/ (paper's cm, deg, N cm/deg) -> SI dataclass."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..config import load_toml, require
from ..errors import ConfigError

CM = 0.01
DEG = np.pi / 180.0


@dataclass(frozen=True)
class DeviceConfig:
    """Foot-interface parameters in SI units (m, rad, N, N m/rad).

    base_points, mobile_points: A_i in O and B_i in C, (6, 2) m.
    k: compression stiffness per spring (6,) N/m; s0: spring compression free -> home (m);
    travel: home -> fully compressed (m); pretension: f_0i (6,) N = k * s0.
    k_pitch: (k7, k8) N m/rad; levers: (b7, b8) m; theta_stop: rad.
    workspace: (4,) per-DOF limits (x, y m; phi, theta rad).
    """

    base_points: np.ndarray
    mobile_points: np.ndarray
    k: np.ndarray
    s0: float
    travel: float
    pretension: np.ndarray
    k_pitch: tuple[float, float]
    levers: tuple[float, float]
    theta_stop: float
    workspace: np.ndarray
    force_tolerance: float = 0.5
    max_force: float = 250.0
    fk_tolerance: float = 1e-3
    #: closure residual allowed per m of the largest spring deflection (manufacturing tolerance)
    fk_tolerance_per_deflection: float = 0.15
    bottom_tolerance: float = 0.05
    push_stiffness: float = 1000.0
    push_radius: float = 0.10
    isometric_share: float = 0.4
    source: str = field(default="<dict>")

    @classmethod
    def from_toml(cls, path: str | Path) -> "DeviceConfig":
        return cls.from_dict(load_toml(path), str(path))

    @classmethod
    def from_dict(cls, d: dict, where: str = "<dict>") -> "DeviceConfig":
        from ..schema import check
        from ..schemas import FOOT_INTERFACE

        check(d, FOOT_INTERFACE, where)   # types, finite, ranges, unknown keys: first
        def num(sec: str, key: str, default=None, positive=True):
            tab = d.get(sec, {}) if default is not None else require(d, sec, where)
            val = tab.get(key, default) if default is not None else require(tab, key, f"{where} [{sec}]")
            try:
                arr = np.asarray(val, dtype=float)
            except (TypeError, ValueError):
                raise ConfigError(f"{where} [{sec}] {key}: not a number ({val!r})") from None
            if not np.all(np.isfinite(arr)) or (positive and np.any(arr <= 0)):
                raise ConfigError(f"{where} [{sec}] {key}: must be finite and > 0 (got {val!r})")
            return arr

        geo = require(d, "geometry", where)
        pts = []
        for key in ("base_points_cm", "mobile_points_cm"):
            try:
                arr = np.asarray(require(geo, key, f"{where} [geometry]"), dtype=float) * CM
            except (TypeError, ValueError):
                raise ConfigError(f"{where} [geometry] {key}: must be 6 [x, y] pairs in cm") from None
            if arr.shape != (6, 2) or not np.all(np.isfinite(arr)):
                raise ConfigError(f"{where} [geometry] {key}: must be 6 [x, y] pairs in cm, got shape {arr.shape}")
            pts.append(arr)
        k = num("compression_springs", "stiffness_n_per_m") * np.ones(6)
        if k.shape != (6,):
            raise ConfigError(f"{where} [compression_springs] stiffness_n_per_m: one value or six")
        free = float(num("compression_springs", "free_length_cm")) * CM
        home = float(num("compression_springs", "home_length_cm")) * CM
        solid = float(num("compression_springs", "solid_length_cm")) * CM
        f0 = float(num("compression_springs", "pretension_n"))
        if not free > home > solid:
            raise ConfigError(f"{where} [compression_springs]: need free > home > solid length")
        if np.max(np.abs(k * (free - home) - f0)) > 0.01 * f0:
            raise ConfigError(
                f"{where} [compression_springs]: stiffness * (free - home) = {k[0] * (free - home):.3g} N "
                f"differs from pretension {f0} N by more than 1%; make them consistent (eq. (7))"
            )
        ktor = float(num("pitch", "torsion_stiffness_ncm_per_deg")) * CM / DEG
        ws = np.array(
            [
                float(num("workspace", "x_cm")) * CM,
                float(num("workspace", "y_cm")) * CM,
                float(num("workspace", "phi_deg")) * DEG,
                float(num("workspace", "theta_deg")) * DEG,
            ]
        )
        cfg = cls(
            base_points=pts[0],
            mobile_points=pts[1],
            k=k,
            s0=free - home,
            travel=home - solid,
            pretension=k * (free - home),
            k_pitch=(ktor, ktor),
            levers=(float(num("pitch", "lever_sole_cm")) * CM, float(num("pitch", "lever_heel_cm")) * CM),
            theta_stop=float(num("pitch", "stop_deg")) * DEG,
            workspace=ws,
            force_tolerance=float(num("sensors", "force_tolerance_n", 0.5)),
            max_force=float(num("sensors", "max_force_n", 250.0)),
            fk_tolerance=float(num("sensors", "fk_residual_tolerance_mm", 1.0)) * 1e-3,
            fk_tolerance_per_deflection=float(num("sensors", "fk_residual_per_deflection", 0.15)),
            bottom_tolerance=float(num("sensors", "bottom_tolerance_n", 0.05)),
            push_stiffness=float(num("intent", "push_stiffness_n_per_m", 1000.0)),
            push_radius=float(num("intent", "push_radius_cm", 10.0)) * CM,
            isometric_share=float(num("modes", "isometric_share", 0.4)),
            source=where,
        )
        for a in (cfg.base_points, cfg.mobile_points, cfg.k, cfg.pretension, cfg.workspace):
            a.setflags(write=False)
        return cfg

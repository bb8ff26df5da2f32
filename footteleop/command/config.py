"""The command law's configuration: ``robots/teleop.toml`` [command], loaded into SI units.

Key names carry their units (``gain_deg``, ``limits_mm``, ``rate_gain_deg_s_per_Nm``); the loader
converts deg -> rad and mm -> m, checks that a rate gain's ``_per_N`` / ``_per_Nm`` suffix matches
its source DOF (x, y excess is a force in N; phi, theta excess a torque in N m) and raises a
one-line :class:`~footteleop.errors.ConfigError` naming the file and key otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..config import load_toml, require
from ..errors import ConfigError
from ..paths import robot_file

#: RCM coordinates in the order the IK uses: r = (pan, tilt, insertion, roll).
COORDINATES = ("pan", "tilt", "insertion", "roll")
#: Foot DOFs in the order the device and the mapping use: D = (x, y, phi, theta).
FOOT_DOFS = ("x", "y", "phi", "theta")
_LINEAR = {"insertion"}           # configured in mm; the others in deg
_FORCE_DOFS = {"x", "y"}          # excess in N; phi, theta in N m


@dataclass(frozen=True)
class AxisConfig:
    """One RCM coordinate's law, SI units (m or rad for the coordinate; N or N m for the excess).

    source: index into D = (x, y, phi, theta). sign: +1 or -1 (invert).
    gain: coordinate displacement at |u| = 1 (m or rad). rate_gain: (m or rad)/s per N or N m.
    rate_max: clamp on the rate part, (m or rad)/s. limits: (lo, hi) saturation, m or rad.
    deadband: a fraction in [0, 1), or None for the subject model's zero band.
    """

    name: str
    source: int
    sign: float
    gain: float
    rate_gain: float
    rate_max: float
    limits: tuple[float, float]
    deadband: float | None


@dataclass(frozen=True)
class CommandConfig:
    """Everything the command stage needs (defaults = robots/teleop.toml as shipped)."""

    axes: tuple[AxisConfig, ...]
    start_engaged: bool = False
    engage_ramp: float = 0.25          # s
    limit_brake: float = 0.10          # s
    deadband_scale: float = 1.0
    force_min: float = -20.0           # N
    force_max: float = 120.0           # N
    deadman_tolerance: float = 0.25    # N
    deadman_hold: float = 0.30         # s
    deadman_release: float = 0.40      # N
    input_timeout: float = 0.10        # s
    # the coupled tilt floor of the robot's [rcm] (footteleop/tilt_floor.py), set by
    # with_limits; None: tilt's lower limit is the plain box's
    tilt_floor: object = None
    source: str = field(default="", compare=False)

    # Per-coordinate arrays, (4,) in COORDINATES order, for the vectorised law.
    def arrays(self) -> dict[str, np.ndarray]:
        ax = self.axes
        return {
            "source": np.array([a.source for a in ax], dtype=np.intp),
            "sign": np.array([a.sign for a in ax]),
            "gain": np.array([a.gain for a in ax]),
            "rate_gain": np.array([a.rate_gain for a in ax]),
            "rate_max": np.array([a.rate_max for a in ax]),
            "lo": np.array([a.limits[0] for a in ax]),
            "hi": np.array([a.limits[1] for a in ax]),
        }

    def with_limits(self, lo, hi, tilt_floor=None) -> "CommandConfig":
        """The same config with every coordinate's limits intersected with ``[lo, hi]`` (4,),
        and tilt's lower limit raised to ``tilt_floor`` (a footteleop.tilt_floor.TiltFloor, the
        robot's [rcm]; None: none) at shallow insertion."""
        axes = []
        for a, l, h in zip(self.axes, lo, hi):
            nl, nh = max(a.limits[0], float(l)), min(a.limits[1], float(h))
            if not nl < nh:
                raise ConfigError(f"{self.source or 'command'}: limits of {a.name} "
                                  f"{a.limits} do not overlap the robot's [{l}, {h}]")
            axes.append(replace(a, limits=(nl, nh)))
        if tilt_floor is None:
            tilt_floor = self.tilt_floor
        if tilt_floor is not None:
            t, i = axes[COORDINATES.index("tilt")], axes[COORDINATES.index("insertion")]
            top = tilt_floor.at(i.limits[0])
            if not top < t.limits[1]:
                raise ConfigError(f"{self.source or 'command'}: the robot's tilt floor "
                                  f"({math.degrees(top):.1f} deg at the insertion limit "
                                  f"{i.limits[0] * 1e3:g} mm) is above tilt's upper limit "
                                  f"{math.degrees(t.limits[1]):.1f} deg")
        return replace(self, axes=tuple(axes), tilt_floor=tilt_floor)


def _unit(name: str) -> tuple[str, float]:
    return ("mm", 1e-3) if name in _LINEAR else ("deg", math.pi / 180.0)


def _number(table: dict, key: str, where: str) -> float:
    v = require(table, key, where)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ConfigError(f"{where}: {key} must be a finite number, got {v!r}")
    return float(v)


def _axis(name: str, t: dict, where: str) -> AxisConfig:
    where = f"{where} [command.axes.{name}]"
    src = require(t, "source", where)
    if src not in FOOT_DOFS:
        raise ConfigError(f"{where}: source must be one of {FOOT_DOFS}, got {src!r}")
    u, scale = _unit(name)
    per = "N" if src in _FORCE_DOFS else "Nm"
    rate_key = f"rate_gain_{u}_s_per_{per}"
    if rate_key not in t:
        other = [k for k in t if k.startswith("rate_gain")]
        raise ConfigError(f"{where}: missing key {rate_key!r} (source {src} has an excess in "
                          f"{per.replace('Nm', 'N m')}; found {other or 'none'})")
    gain = _number(t, f"gain_{u}", where) * scale
    rate_gain = _number(t, rate_key, where) * scale
    rate_max = _number(t, f"rate_max_{u}_s", where) * scale
    lim = require(t, f"limits_{u}", where)
    if not (isinstance(lim, list) and len(lim) == 2 and all(isinstance(v, (int, float)) for v in lim)
            and lim[0] < lim[1]):
        raise ConfigError(f"{where}: limits_{u} must be [lo, hi] with lo < hi, got {lim!r}")
    db = t.get("deadband", "zero_band")
    if db == "zero_band":
        deadband = None
    elif isinstance(db, (int, float)) and not isinstance(db, bool) and 0.0 <= db < 1.0:
        deadband = float(db)
    else:
        raise ConfigError(f"{where}: deadband must be \"zero_band\" or a number in [0, 1), got {db!r}")
    if rate_max <= 0 or rate_gain < 0:
        raise ConfigError(f"{where}: rate_max must be > 0 and rate_gain >= 0")
    inv = t.get("invert", False)
    if not isinstance(inv, bool):
        raise ConfigError(f"{where}: invert must be true or false, got {inv!r}")
    return AxisConfig(name, FOOT_DOFS.index(src), -1.0 if inv else 1.0, gain, rate_gain, rate_max,
                      (lim[0] * scale, lim[1] * scale), deadband)


def load_command_config(path: str | Path = "teleop.toml") -> CommandConfig:
    """Read the [command] section of ``path`` (a file in robots/ by name, or a path)."""
    from ..schemas import TELEOP

    p = robot_file(str(path))
    data = load_toml(p, TELEOP)
    where = str(p)
    c = require(data, "command", where)
    axes_t = require(c, "axes", f"{where} [command]")
    missing = [n for n in COORDINATES if n not in axes_t]
    if missing:
        raise ConfigError(f"{where} [command.axes]: missing {missing}; give one table per "
                          f"RCM coordinate {COORDINATES}")
    axes = tuple(_axis(n, axes_t[n], where) for n in COORDINATES)
    g = c.get("guard", {})
    d = c.get("deadman", {})
    i = c.get("input", {})
    cfg = CommandConfig(
        axes=axes,
        start_engaged=bool(c.get("start_engaged", False)),
        engage_ramp=float(c.get("engage_ramp_s", 0.25)),
        limit_brake=float(c.get("limit_brake_s", 0.10)),
        deadband_scale=float(c.get("deadband_scale", 1.0)),
        force_min=float(g.get("force_min_N", -20.0)),
        force_max=float(g.get("force_max_N", 120.0)),
        deadman_tolerance=float(d.get("tolerance_N", 0.25)),
        deadman_hold=float(d.get("hold_ms", 300.0)) * 1e-3,
        deadman_release=float(d.get("release_N", 0.40)),
        input_timeout=float(i.get("timeout_ms", 100.0)) * 1e-3,
        source=where,
    )
    if not cfg.force_min < cfg.force_max:
        raise ConfigError(f"{where} [command.guard]: force_min_N must be < force_max_N")
    if not 0 < cfg.deadman_tolerance <= cfg.deadman_release:
        raise ConfigError(f"{where} [command.deadman]: need 0 < tolerance_N <= release_N")
    if cfg.engage_ramp < 0 or cfg.limit_brake < 0 or cfg.input_timeout <= 0:
        raise ConfigError(f"{where} [command]: engage_ramp_s, limit_brake_s >= 0 and "
                          "input timeout_ms > 0 required")
    return cfg

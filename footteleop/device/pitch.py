"""Pitch pedal: two one-way torsion modules with load cells 7 (sole) and 8 (heel), eqs. (8), (10).

    M_x = f7 b7 - f8 b8,      theta = M_x / K_p,   K_p = k7 if M_x > 0 else k8.

theta+ is toe up (TU). With eq. (10) and theta = M_x / K_p, a positive (toe-up) torque must come
from cell 7: the sole module loads (its cell reading rises) when the toe lifts, the heel module
when the toe goes down. No pretension on 7 and 8: the unloaded module reads ~0. Beyond the
+-theta_stop mechanical stop the pedal stops and the torque keeps rising (isometric): the extra
torque is ``pitch_excess``. All in SI: N, m, rad, N m.
"""

from __future__ import annotations

import numpy as np


def pitch_torque(f7, f8, levers) -> np.ndarray:
    """M_x = f7 b7 - f8 b8 (N m), eq. (10)."""
    return np.asarray(f7, dtype=float) * levers[0] - np.asarray(f8, dtype=float) * levers[1]


def pitch_stiffness(M, k_pitch) -> np.ndarray:
    """K_p = k7 if M_x > 0 else k8 (N m/rad), eq. (10)."""
    return np.where(np.asarray(M) > 0, k_pitch[0], k_pitch[1])


def pitch_angle(f7, f8, levers, k_pitch, stop) -> np.ndarray:
    """theta (rad), eq. (8), saturated at the mechanical stop."""
    M = pitch_torque(f7, f8, levers)
    return np.clip(M / pitch_stiffness(M, k_pitch), -stop, stop)


def pitch_excess(f7, f8, levers, k_pitch, stop) -> np.ndarray:
    """Torque beyond the stop, signed (N m); 0 inside, continuous, starting from 0 at the stop."""
    M = pitch_torque(f7, f8, levers)
    lim = pitch_stiffness(M, k_pitch) * stop
    return np.sign(M) * np.maximum(np.abs(M) - lim, 0.0)


def pitch_forces(theta, extra_torque, levers, k_pitch) -> np.ndarray:
    """Readings (f7, f8) (..., 2) for pedal angle theta plus an isometric torque beyond the stop.

    M = K_p theta + extra_torque; the toe-up module (7) carries M > 0, the toe-down one (8) M < 0.
    """
    theta = np.asarray(theta, dtype=float)
    M = np.where(theta > 0, k_pitch[0], k_pitch[1]) * theta + extra_torque
    return np.stack([np.maximum(M, 0.0) / levers[0], np.maximum(-M, 0.0) / levers[1]], axis=-1)

"""``kinematic``: the paper's baseline mapping, forward kinematics and pitch (eqs. 5, 7, 9-10).

r = pose(f_c) - pose(f_0): Hooke (eq. 7) turns the six spring readings into guide lengths, the
forward kinematics (eq. 5, via ``FootInterface.pose_from_forces_batch``) gives (x, y, phi), the
pitch module (eqs. 8, 10) gives theta; re-zeroed at the block's home pose. Then the piecewise
min-max of ``Mapping`` and the zero band of section VI. In isometric mode the pose saturates at
the boundary, so this mapping never goes past +-1 (plus noise). ``step`` uses the device's
float-only single-sample pose (equal to the batch row to ~1 ulp), ``_raw`` the batch one (the
reference).
"""

from __future__ import annotations

import hashlib
import weakref

import numpy as np

from ..errors import KinematicsError
from ..schema import Str, StrList, Table
from .base import Mapping


#: per device: a batch's bytes -> its poses (n, 4). The fits' cross-validation and the evaluation
#: ask for the poses of the same filtered blocks again and again (every method of a subject,
#: both normalisations). Whole batches, not rows: a vectorised Gauss-Newton row depends on the
#: batch at the 1e-16 level, and a cached result must be the one computed now, to the bit.
_POSES: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()
_POSES_MAX = 64


def pose_from_forces(device, F: np.ndarray) -> np.ndarray:
    """Poses (n, 4) from readings (n, 8): ``device.pose_from_forces_batch``; where that refuses
    the lengths (closure residual over tolerance, which happens with filtered readings at a
    bottomed spring: the average of a contact force and a free reading gives lengths no rigid
    pose meets), the Gauss-Newton least-squares pose of the same lengths (eq. 4) instead.
    A batch seen before (same device, same bytes) comes from a small cache."""
    F = np.ascontiguousarray(np.atleast_2d(np.asarray(F, float)))
    try:
        cache = _POSES.setdefault(device, {})
    except TypeError:                       # a device that cannot be weakly referenced
        return _poses(device, F)
    key = (F.shape, hashlib.sha1(F.tobytes()).digest())
    if key not in cache:
        if len(cache) >= _POSES_MAX:
            cache.pop(next(iter(cache)))
        cache[key] = _poses(device, F)
    return cache[key].copy()


def _poses(device, F: np.ndarray) -> np.ndarray:
    try:
        return device.pose_from_forces_batch(F)
    except KinematicsError:
        from ..device import kinematics as kin
        from ..device.pitch import pitch_angle

        cfg = device.config
        L = device.lengths_from_forces(device.check_forces(F))
        X, _ = kin.forward_numerical(device.base_points, device.mobile_points, L)
        theta = pitch_angle(F[:, 6], F[:, 7], cfg.levers, cfg.k_pitch, cfg.theta_stop)
        return np.column_stack([X, theta])


def pose_minus_home(device, F: np.ndarray, home: np.ndarray) -> np.ndarray:
    """pose(F) - pose(home), home (8,) for all rows or one row per sample (n, 8) (a fit on
    several blocks, each with its own tare)."""
    h = np.atleast_2d(np.asarray(home, float))
    if len(h) == 1:
        return pose_from_forces(device, F) - pose_from_forces(device, h)[0]
    u, inv = np.unique(h, axis=0, return_inverse=True)
    return pose_from_forces(device, F) - pose_from_forces(device, u)[inv.ravel()]


class KinematicMapping(Mapping):
    name = "kinematic"

    def __init__(self, device=None):
        super().__init__()
        self.device = device
        self._home_pose = None        # (home bytes, device, pose (4,)) of the one-sample path

    def _dev(self):
        if self.device is None:
            from ..device import FootInterface

            self.device = FootInterface.default()
        return self.device

    def _fit_raw(self, cal, device, F, home) -> None:
        self.device = device

    def _raw(self, F, home):
        return pose_minus_home(self._dev(), F, home)

    def _raw_list(self, f):
        """One sample: the device's float-only pose (``device.pose_from_forces``, device/fast.py,
        equal to the batch row to ~1 ulp; ~us instead of the batch solver's ~ms on one row) minus
        the home's pose, computed as ``_raw`` does and kept while home is unchanged. Where the
        single-sample path refuses the lengths (KinematicsError), the batch form's fallback
        (``_poses``: Gauss-Newton least squares), as ``_raw`` on that row."""
        dev = self._dev()
        try:
            p = dev.pose_from_forces(f)
        except KinematicsError:
            p = _poses(dev, f[None, :])[0]
        key = self.home.tobytes()
        hp = self._home_pose
        if hp is None or hp[0] != key or hp[1] is not dev:
            hp = self._home_pose = (key, dev, pose_from_forces(dev, self.home[None, :])[0].tolist())
        x, y, phi, th = p.tolist()
        hx, hy, hphi, hth = hp[2]
        return [x - hx, y - hy, phi - hphi, th - hth]

    PARAMS = Table({"device": Str(max_len=256), "units": StrList(max_n=4)})

    def _params(self) -> dict:
        return {"device": "FootInterface.default()", "units": ["m", "m", "rad", "rad"]}

    def _load_params(self, d: dict) -> None:
        pass

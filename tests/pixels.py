"""Shared helpers for the tests that read arms out of headless screenshots."""

import numpy as np

from footteleop.viewer.scene import ARM_COLORS


def project(camera, target, fov_deg, pts, w, h):
    """World points -> pixel (u, v) for meshcat's perspective camera at ``camera`` looking at
    ``target`` with vertical field of view ``fov_deg``, in a w x h image."""
    c, t = np.asarray(camera, float), np.asarray(target, float)
    f = (t - c) / np.linalg.norm(t - c)
    r = np.cross(f, [0, 0, 1.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    d = np.atleast_2d(pts) - c
    zc = d @ f
    k = np.tan(np.radians(fov_deg) / 2)
    nx, ny = (d @ r) / (zc * k * w / h), (d @ u) / (zc * k)
    return np.stack([(nx + 1) / 2 * w, (1 - ny) / 2 * h], axis=1)


def hue_class(img):
    """Per pixel: index of the arm colour (order of ARM_COLORS) it shows, or -1."""
    from matplotlib.colors import rgb_to_hsv

    hsv = rgb_to_hsv(img[..., :3])
    ref = rgb_to_hsv(np.array([c[:3] for c in ARM_COLORS.values()]))[:, 0]
    dh = np.abs(hsv[..., 0, None] - ref)
    dh = np.minimum(dh, 1 - dh)
    cls = dh.argmin(-1)
    ok = (dh.min(-1) < 0.04) & (hsv[..., 1] > 0.55) & (hsv[..., 2] > 0.25)
    return np.where(ok, cls, -1)

"""Foot-path error E of section V-B: mean distance of P to its projection on the desired path.

The desired path of direction ``code`` is the ray from home (P = 0) along
u = intent(code) / ||intent(code)|| in P space (P from ``foot_point``, so all four components are
metres of comparable range). For a sample p, the projection is p_hat = max(p . u, 0) u: points
*behind* home (p . u < 0, e.g. an overshoot on the way back) project onto home itself, so their
error is ||p||, not the distance to the line through home. The ray is not clipped at the
workspace boundary (the paper does not say; holding at the boundary keeps p . u <= boundary).

E = (1/N) sum_i ||p_i - p_hat_i||, over the N samples given: remove static samples first
(``footteleop.signal.static_mask``) as the paper does.
"""

from __future__ import annotations

import numpy as np

from ..directions import HOME, DirectionError, intent
from ._base import MetricError


def _unit(code: str) -> np.ndarray:
    if code == HOME:
        raise MetricError("foot_path_error: 'home' has no desired path; pass a movement code")
    try:
        u = intent(code)
    except DirectionError as e:
        raise MetricError(str(e)) from None
    return u / np.linalg.norm(u)


def path_errors(P, code: str) -> np.ndarray:
    """||e_i|| (n,) in m: distance of each P_i (n, 4) to the desired ray of ``code``."""
    P = np.asarray(P, dtype=float)
    if P.ndim != 2 or P.shape[1] != 4:
        raise MetricError(f"foot_path_error: P of shape {P.shape}, expected (n, 4)")
    u = _unit(code)
    t = np.maximum(P @ u, 0.0)
    return np.linalg.norm(P - t[:, None] * u, axis=1)


def foot_path_error(P, code: str) -> float:
    """E (m): mean of ``path_errors``; MetricError for an empty trajectory."""
    e = path_errors(P, code)
    if e.size == 0:
        raise MetricError("foot_path_error: no samples (all static?); nothing to score")
    return float(e.mean())

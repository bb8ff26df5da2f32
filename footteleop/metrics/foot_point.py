"""The reference point P of section V-B: pose D = (x, y, phi, theta) -> P (m, m, m, m).

P = [0, d, 0, 0] in the pedal frame {C}, d = 0.115 m. Its displacement from home is
P_x = x, P_y = y, P_phi = sign(phi) * s * sqrt((d sin phi)^2 + (d - d cos phi)^2)
= sign(phi) * s * 2 d |sin(phi / 2)| (the chord P travels when the pedal yaws), with
s = 2 / 2.5 so that phi's +-2.5 cm range matches the +-2 cm of the others, and
P_theta = d sin theta. The paper gives P_phi only squared; the sign of phi is kept so that
LT and RT stay distinguishable.
"""

from __future__ import annotations

import numpy as np

from ._base import MetricError

#: Distance from the pedal centre C to the reference point P (m), section V-B.
D_REF = 0.115
#: Scale on P_phi (section V-B): brings phi's 2.5 cm range to 2 cm.
S_PHI = 2.0 / 2.5


def foot_point(D, d: float = D_REF, s: float = S_PHI) -> np.ndarray:
    """P (n, 4) in m from poses D (n, 4) (m, m, rad, rad); a single (4,) pose gives (4,)."""
    D = np.asarray(D, dtype=float)
    if D.shape[-1:] != (4,) or D.ndim not in (1, 2):
        raise MetricError(f"foot_point: D of shape {D.shape}, expected (n, 4) = (x, y, phi, theta)")
    phi, theta = D[..., 2], D[..., 3]
    P = np.empty_like(D)
    P[..., 0] = D[..., 0]
    P[..., 1] = D[..., 1]
    P[..., 2] = np.sign(phi) * s * np.sqrt((d * np.sin(phi)) ** 2 + (d - d * np.cos(phi)) ** 2)
    P[..., 3] = d * np.sin(theta)
    return P

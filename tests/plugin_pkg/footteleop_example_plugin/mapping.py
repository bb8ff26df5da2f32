"""``springs``: a linear decoder, DOF i = a fixed combination of the spring forces (f - f0)."""

from __future__ import annotations

import numpy as np

from footteleop.mapping.base import Mapping

# rows: x, y, phi, theta from f1..f8 (a plausible sign pattern for the 6-RPR layout; tests only)
W = np.array([[1, -1, 0, 0, -1, 1, 0, 0],
              [1, 1, -1, -1, 1, 1, 0, 0],
              [1, -1, 1, -1, 1, -1, 0, 0],
              [0, 0, 0, 0, 0, 0, 1, -1]], dtype=float) / 4.0


class SpringsMapping(Mapping):
    name = "springs"

    def _fit_raw(self, cal, device, F, home) -> None:
        pass

    def _raw(self, F, home):
        return (np.atleast_2d(np.asarray(F, float)) - home) @ W.T

    def _params(self) -> dict:
        return {"W": W.tolist()}

    def _load_params(self, d: dict) -> None:
        pass

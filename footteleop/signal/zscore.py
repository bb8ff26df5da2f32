"""Z-score normalisation of the delta forces, f_n = (f - mean) / sigma (section VI, eq. ICA).

``fit`` estimates per-channel mean and population standard deviation (ddof = 0, as
scikit-learn's StandardScaler; MATLAB's ``zscore`` uses ddof = 1, a factor sqrt(n/(n-1)) that is
negligible for calibration blocks of thousands of samples; pass ``ddof=1`` to match it).
A channel whose std is below ``min_std`` (a dead or disconnected load cell) raises SignalError,
unless ``eps`` is given: then std is floored at ``eps`` (N) and the channel maps to ~0.
"""

from __future__ import annotations

import json

import numpy as np

from ._base import SignalError, as_batch, as_sample


class ZScore:
    """Per-channel standardisation; params are JSON-serialisable (``to_dict``/``from_dict``)."""

    def __init__(self, eps: float | None = None, min_std: float = 1e-9, ddof: int = 0):
        self.eps = eps
        self.min_std = float(min_std)
        self.ddof = int(ddof)
        self.mean: np.ndarray | None = None
        self.std: np.ndarray | None = None

    def fit(self, samples) -> "ZScore":
        """Estimate mean and std (c,) from samples (n, c); returns self."""
        X = as_batch(samples, None, "ZScore.fit")
        if X.shape[0] <= self.ddof or not np.all(np.isfinite(X)):
            raise SignalError(
                f"ZScore.fit: need > {self.ddof} finite samples, got shape {X.shape}"
                " (with NaN/inf: clean the recording first)"
            )
        mean = X.mean(axis=0)
        std = X.std(axis=0, ddof=self.ddof)
        if self.eps is not None:
            std = np.maximum(std, float(self.eps))
        else:
            bad = np.nonzero(std < self.min_std)[0]
            if bad.size:
                raise SignalError(
                    f"ZScore.fit: channel(s) {bad.tolist()} are constant (std < {self.min_std} N):"
                    " check the load cell, or pass eps= to floor the std"
                )
        self.mean, self.std = mean, std
        return self

    def _need(self, where: str) -> int:
        if self.mean is None:
            raise SignalError(f"{where}: ZScore is not fitted; call fit(X) or from_dict(...)")
        return self.mean.shape[0]

    def transform(self, samples) -> np.ndarray:
        """(n, c) -> (n, c) standardised."""
        X = as_batch(samples, self._need("ZScore.transform"), "ZScore.transform")
        return (X - self.mean) / self.std

    batch = transform

    def step(self, sample, out: np.ndarray | None = None) -> np.ndarray:
        """(c,) -> (c,) standardised; same arithmetic as ``transform``."""
        x = as_sample(sample, self._need("ZScore.step"), "ZScore.step")
        if out is None:
            out = np.empty_like(x)
        np.subtract(x, self.mean, out=out)
        out /= self.std
        return out

    def reset(self) -> None:
        """Stateless while running: nothing to reset (the fit is kept)."""

    def to_dict(self) -> dict:
        """{"type": "zscore", "mean": [...], "std": [...], "ddof": int} (N)."""
        self._need("ZScore.to_dict")
        return {"type": "zscore", "mean": self.mean.tolist(), "std": self.std.tolist(),
                "ddof": self.ddof}

    @classmethod
    def from_dict(cls, d: dict) -> "ZScore":
        """Inverse of ``to_dict`` (validates shapes and positivity)."""
        try:
            mean = np.asarray(d["mean"], dtype=float)
            std = np.asarray(d["std"], dtype=float)
            ddof = int(d.get("ddof", 0))
        except (KeyError, TypeError, ValueError) as e:
            raise SignalError(f"ZScore.from_dict: malformed params ({e}); expected mean, std") from e
        if d.get("type", "zscore") != "zscore":
            raise SignalError(f"ZScore.from_dict: type {d.get('type')!r} is not 'zscore'")
        if mean.ndim != 1 or mean.shape != std.shape or not np.all(std > 0) \
                or not np.all(np.isfinite(mean)) or not np.all(np.isfinite(std)):
            raise SignalError("ZScore.from_dict: mean and std must be equal-length, finite, std > 0")
        z = cls(ddof=ddof)
        z.mean, z.std = mean, std
        return z

    def to_json(self) -> str:
        return json.dumps(self.to_dict())

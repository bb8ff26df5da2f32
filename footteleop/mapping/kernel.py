"""``kernel``: ours, the default: kernel ridge with random Fourier features (RFF).

``ridge`` with a non-linear feature map, so that coupling which is not linear in force (bottomed
springs and isometric pushes, guide friction, a subject who combines two DOFs differently from
the sum of the two singles) can be decoded too:

    z = (f_c - f_0) / sigma                 delta forces over their calibration sd (8,)
    phi(z) = [z, c (cos(Omega z + b) - cos b)]     Omega (D x 8) ~ N(0, 1/ell^2), b ~ U(0, 2 pi),
                                            c = sqrt(2/D); the "- cos b" keeps phi(0) = 0, so
                                            home maps to exactly 0
    r = W phi(z),   W (4 x (8 + D)) = argmin sum_k w_k ||W phi(z_k) - y_k||^2 + lam ||W||^2

(Rahimi & Recht 2007: E[c^2 cos(..)cos(..)] is the Gaussian kernel exp(-|z - z'|^2 / (2 ell^2)),
so this is kernel ridge regression at the cost of a linear model.) Targets y_k = intent(code_k)
x progress as in ``ridge``. The linear part keeps the map proportional far from the data (in
isometric mode r keeps growing past 1 along the linear part; the cosine part is bounded).

Hyper-parameters (ell, lam, the weight w of diagonal samples under protocol v2) are chosen on
the calibration data only (never on a test block), from a small grid that includes the purely
linear model (ell = inf):

* leave-one-trial-out over the three trials (held-out trial's moving samples, min-max of the
  training fold's outputs, section VI rule), and, under protocol v2, also
* leave-one-diagonal-out over the four calibration diagonals (fit without that diagonal's
  trials, score on them): the estimate of accuracy on *combinations not calibrated on*, which
  is what set 3 (the eight held-out diagonals) asks for. The score is the mean of the two.

The fit caches one Gram matrix per (trial, code) group, so every fold is a sum of groups and a
(8 + D)^2 solve. ``step`` is three small matrix-vector products and D cosines (D = 64: ~5 us).
Everything saves as JSON arrays (Omega, b, W, sigma).
"""

from __future__ import annotations

import math

import numpy as np

from ..directions import DIAGONAL, HOME
from ..metrics import direction_accuracy
from .base import Mapping, _mat, _vec, apply_scale, piecewise_scale
from .ica import zscore_sigma
from .ridge import _targets

N_FEATURES = 64
ELLS = (math.inf, 2.0, 4.0, 8.0)
LAMBDAS = (0.1, 1.0, 10.0)
DIAGONAL_WEIGHTS = (0.3, 1.0)


def rff(z: np.ndarray, Om: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Features (n, 8 + D) of z (n, 8): [z, sqrt(2/D) (cos(z Om^T + b) - cos b)]."""
    if Om.shape[0] == 0:
        return z
    c = math.sqrt(2.0 / Om.shape[0])
    return np.hstack([z, c * (np.cos(z @ Om.T + b) - np.cos(b))])


class KernelMapping(Mapping):
    name = "kernel"
    protocol = "v2"

    def __init__(self, n_features: int = N_FEATURES, ells=ELLS, lambdas=LAMBDAS,
                 diagonal_weights=DIAGONAL_WEIGHTS, random_state: int = 0):
        super().__init__()
        self.n_features = int(n_features)
        self.ells = tuple(ells)
        self.lambdas = tuple(lambdas)
        self.diagonal_weights = tuple(diagonal_weights)
        self.seed = random_state
        self.sigma = np.ones(8)
        self.Om = np.zeros((0, 8))
        self.b = np.zeros(0)
        self.W = np.zeros((4, 8))
        self.ell = math.inf
        self.lam = float("nan")
        self.wdiag = 1.0
        self._prep()

    # -- features ------------------------------------------------------------------------------
    def _draw(self, ell: float) -> tuple[np.ndarray, np.ndarray]:
        if not math.isfinite(ell):
            return np.zeros((0, 8)), np.zeros(0)
        rng = np.random.default_rng(self.seed)
        Om = rng.standard_normal((self.n_features, 8)) / ell
        return Om, rng.uniform(0.0, 2.0 * math.pi, self.n_features)

    def _prep(self) -> None:
        """Float-path constants of ``_raw_one``: 1/sigma, cos b, and W split and pre-scaled."""
        D = self.Om.shape[0]
        self._inv_sigma = 1.0 / self.sigma
        self._cb = np.cos(self.b)
        self._Wl = np.ascontiguousarray(self.W[:, :8])
        self._Wn = np.ascontiguousarray(self.W[:, 8:] * (math.sqrt(2.0 / D) if D else 0.0))

    # -- fitting -------------------------------------------------------------------------------
    def _fit_raw(self, cal, device, F, home) -> None:
        from .evaluation import moving_mask

        f = F - home
        self.sigma = zscore_sigma(f)
        z = f / self.sigma
        Y, _ = _targets(z, cal, "progress")
        moving = moving_mask(F, home, device, cal.sample_rate_hz)
        is_diag = np.isin(cal.target, DIAGONAL)
        weights = self.diagonal_weights if is_diag.any() else (1.0,)
        # groups: one per (trial, code) movement, rests in group 0 (always trained on)
        keys = {}
        gid = np.array([0 if c == HOME else keys.setdefault((int(t), c), len(keys) + 1)
                        for c, t in zip(cal.target, cal.trial)])
        folds = [("trial", gid_mask(gid, keys, lambda k, h=h: k[0] == h))
                 for h in (1, 2, 3) if np.any(cal.trial == h)]
        diag_codes = sorted({c for c in cal.target[is_diag]})
        lodo = [("diagonal", gid_mask(gid, keys, lambda k, c=c: k[1] == c)) for c in diag_codes]
        cv = {}
        best = None
        for ell in self.ells:
            Om, b = self._draw(ell)
            P = rff(z, Om, b)
            G = np.zeros((len(keys) + 1, P.shape[1], P.shape[1]))
            C = np.zeros((len(keys) + 1, P.shape[1], 4))
            for g in range(len(keys) + 1):
                m = gid == g
                G[g] = P[m].T @ P[m]
                C[g] = P[m].T @ Y[m]
            gdiag = np.zeros(len(keys) + 1, bool)
            for (t, c), g in keys.items():
                gdiag[g] = c in DIAGONAL
            for w in weights:
                wg = np.where(gdiag, w, 1.0)
                for lam in self.lambdas:
                    score = self._cv(P, G, C, wg, lam, folds, lodo, gid, cal.target, moving)
                    key = f"ell={ell:g}:lam={lam:g}:w={w:g}"
                    cv[key] = score
                    # ties: prefer the simpler model (linear, larger lambda, less diagonal weight)
                    rank = (round(score, 4), -ell if math.isfinite(ell) else 1.0, lam, -w)
                    if best is None or rank > best[0]:
                        best = (rank, ell, lam, w, Om, b, G, C, wg)
        _, self.ell, self.lam, self.wdiag, self.Om, self.b, G, C, wg = best
        self.W = _solve_groups(G, C, wg, np.ones(len(wg), bool), self.lam)
        self._prep()
        self.info = {"cv_accuracy": cv, "chosen": f"ell={self.ell:g}:lam={self.lam:g}:w={self.wdiag:g}",
                     "cv": "leave-one-trial-out" + (" + leave-one-diagonal-out" if lodo else "")
                     + " on the calibration data (protocol " + self.protocol + ")"}

    def _cv(self, P, G, C, wg, lam, folds, lodo, gid, target, moving) -> float:
        def fold_scores(fs):
            out = []
            for _, held in fs:
                test = held[gid]
                W = _solve_groups(G, C, wg, ~held, lam)
                r = P @ W.T
                hi, lo = piecewise_scale(r[~test])
                D = apply_scale(r[test], hi, lo)
                keep = moving[test]
                out.append(direction_accuracy(D[keep], target[test][keep], band=self.zero_band))
            return float(np.nanmean(out)) if out else float("nan")

        s = fold_scores(folds)
        if lodo:
            s = 0.5 * (s + fold_scores(lodo))
        return s

    # -- use -----------------------------------------------------------------------------------
    def _raw(self, F, home):
        return rff((F - home) / self.sigma, self.Om, self.b) @ self.W.T

    def _raw_one(self, f):
        z = (f - self.home) * self._inv_sigma
        r = self._Wl @ z
        if self._Wn.shape[1]:
            r += self._Wn @ (np.cos(self.Om @ z + self.b) - self._cb)
        return r

    # -- persistence ---------------------------------------------------------------------------
    def _params(self) -> dict:
        return {"sigma": self.sigma.tolist(), "omega": self.Om.tolist(), "phase": self.b.tolist(),
                "W": self.W.tolist(), "ell": self.ell if math.isfinite(self.ell) else "inf",
                "lambda": self.lam, "diagonal_weight": self.wdiag,
                "n_features": int(self.Om.shape[0]), "random_state": self.seed,
                "features": "[z, sqrt(2/D) (cos(omega z + phase) - cos(phase))], z = (f - home) / sigma"}

    def _load_params(self, d: dict) -> None:
        self.sigma = _vec(d["sigma"], 8, "sigma")
        D = int(d["n_features"])
        self.Om = _mat(d["omega"], (D, 8), "omega") if D else np.zeros((0, 8))
        self.b = np.asarray(d["phase"], float).reshape(D)
        self.W = _mat(d["W"], (4, 8 + D), "W")
        self.ell = float(d.get("ell", "inf"))
        self.lam = float(d.get("lambda", float("nan")))
        self.wdiag = float(d.get("diagonal_weight", 1.0))
        self.n_features = D
        self._prep()


def gid_mask(gid: np.ndarray, keys: dict, pred) -> np.ndarray:
    """Bool over group ids (len(keys) + 1,): the groups whose (trial, code) key satisfies pred."""
    m = np.zeros(len(keys) + 1, bool)
    for k, g in keys.items():
        m[g] = bool(pred(k))
    return m


def _solve_groups(G, C, wg, train, lam) -> np.ndarray:
    """W (4, p) of the weighted ridge on the training groups: (sum w G + lam I) W^T = sum w C."""
    w = np.where(train, wg, 0.0)
    A = np.tensordot(w, G, axes=1) + lam * np.eye(G.shape[1])
    return np.linalg.solve(A, np.tensordot(w, C, axes=1)).T

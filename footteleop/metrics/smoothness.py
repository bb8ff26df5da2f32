"""Movement smoothness from a speed profile: SPARC and LDLJ (Balasubramanian et al. 2015).

The paper (section V-C) compares smoothness across data sets with the spectral arc length.
Both functions follow the authors' reference implementation (github.com/siva82kb/SPARC),
checked on its example: speed exp(-5 t^2), t = -1:0.01:0.99 (200 samples), fs = 100 Hz gives
SPARC = -1.41403 and LDLJ = -5.81636.
"""

from __future__ import annotations

import numpy as np

from ._base import MetricError


def _speed(speed, where: str) -> np.ndarray:
    v = np.asarray(speed, dtype=float)
    if v.ndim != 1 or v.size < 3 or not np.all(np.isfinite(v)):
        raise MetricError(f"{where}: need a 1-D finite speed profile of >= 3 samples, got {v.shape}")
    return v


def sparc(speed, fs: float, padlevel: int = 4, fc: float = 10.0, amp_th: float = 0.05) -> float:
    """Spectral arc length of a speed profile (dimensionless, <= 0; closer to 0 is smoother).

    V(f) = |FFT(v, nfft)| / max, nfft = 2^(ceil(log2 n) + padlevel), f in [0, fs). Keep f <= fc,
    then the band from the first to the last bin with V >= amp_th (adaptive cut-off), and
    SPARC = - sum sqrt( (df / (f_c' - f_0'))^2 + dV^2 ) over that band.
    """
    v = _speed(speed, "sparc")
    if not fs > 0 or not fc > 0:
        raise MetricError(f"sparc: fs={fs!r} and fc={fc!r} must be positive (Hz)")
    nfft = int(2 ** (np.ceil(np.log2(v.size)) + padlevel))
    f = np.arange(nfft) * (fs / nfft)
    mag = np.abs(np.fft.fft(v, nfft))
    if mag.max() == 0:
        raise MetricError("sparc: the speed profile is all zeros (no movement to score)")
    mag = mag / mag.max()
    keep = f <= fc
    f_sel, m_sel = f[keep], mag[keep]
    above = np.nonzero(m_sel >= amp_th)[0]
    f_sel = f_sel[above[0] : above[-1] + 1]
    m_sel = m_sel[above[0] : above[-1] + 1]
    if f_sel.size < 2:
        return 0.0  # a single spectral bin: no arc (only possible for near-constant speed)
    return float(-np.sum(np.sqrt((np.diff(f_sel) / (f_sel[-1] - f_sel[0])) ** 2
                                 + np.diff(m_sel) ** 2)))


def ldlj(speed, fs: float) -> float:
    """Log dimensionless jerk from a speed profile (<= 0 for real movements; closer to 0 smoother).

    LDLJ = -ln( T^3 / v_peak^2 * sum_k (d2v/dt2)_k^2 * dt ), with d2v/dt2 the second difference
    of v over dt^2 (n - 2 values), dt = 1/fs, v_peak = max |v| and T = n * dt (the reference
    implementation's duration; (n - 1) dt would give -5.80132 instead of -5.81636 on the test
    profile).
    """
    v = _speed(speed, "ldlj")
    if not fs > 0:
        raise MetricError(f"ldlj: fs={fs!r} must be positive (Hz)")
    dt = 1.0 / fs
    peak = np.max(np.abs(v))
    if peak == 0:
        raise MetricError("ldlj: the speed profile is all zeros (no movement to score)")
    jerk = np.diff(v, 2) / dt**2
    dlj = v.size * dt
    dlj = dlj**3 / peak**2 * np.sum(jerk**2) * dt
    if dlj == 0:
        raise MetricError("ldlj: zero jerk (a constant or linear speed profile): the log is undefined")
    return float(-np.log(dlj))

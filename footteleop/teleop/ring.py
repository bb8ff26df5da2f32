"""Fixed-size rings for the live loop's latency percentiles (no allocation per push)."""

from __future__ import annotations

import numpy as np

#: samples kept for the latency percentiles (the last this-many)
LATENCY_RING = 1 << 17


def _pct_us(x: np.ndarray) -> dict:
    if x.size == 0:
        return {"p50": None, "p99": None, "max": None, "n": 0}
    return {"p50": float(np.percentile(x, 50) * 1e6), "p99": float(np.percentile(x, 99) * 1e6),
            "max": float(x.max() * 1e6), "n": int(x.size)}


class Ring:
    """Fixed-size float ring (no allocation per push)."""

    def __init__(self, n: int = LATENCY_RING):
        self.buf = np.zeros(n)
        self.k = 0
        self.count = 0

    def push(self, v: float) -> None:
        self.buf[self.k] = v
        self.k = (self.k + 1) % self.buf.size
        self.count += 1

    def values(self) -> np.ndarray:
        return self.buf[: min(self.count, self.buf.size)].copy()


"""Summaries of latency samples: median, p99, p99.9 and max (and the count).

Samples are durations in integer nanoseconds from ``time.perf_counter_ns``; summaries are in
microseconds (or any unit via ``scale``). p99 is numpy's linear-interpolated 99th percentile.
A summary of a benchmark that could not run is ``None`` plus a reason, never zeros.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class Summary:
    """median, p99, max of n samples, in ``unit`` (us unless said otherwise)."""

    median: float
    p99: float
    max: float
    n: int
    unit: str = "us"
    p999: float | None = None

    def as_dict(self) -> dict:
        return asdict(self)


def summarize(samples_ns, scale: float = 1e-3, unit: str = "us") -> Summary:
    """Summary of durations in ns; ``scale`` converts ns to ``unit`` (1e-3: us, 1e-6: ms).

    Raises ValueError on an empty sample (a benchmark that measured nothing is a bug).
    """
    x = np.asarray(samples_ns, dtype=np.float64) * scale
    if x.size == 0:
        raise ValueError("summarize: no samples")
    return Summary(
        median=float(np.median(x)),
        p99=float(np.percentile(x, 99.0)),
        max=float(x.max()),
        n=int(x.size),
        unit=unit,
        p999=float(np.percentile(x, 99.9)),
    )

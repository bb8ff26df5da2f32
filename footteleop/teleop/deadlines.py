"""Deadline accounting of a periodic loop: per-stage timestamps in a preallocated ring.

Per cycle k the loop stamps its start s_k and the end of each stage (``perf_counter_ns``); the
last stamp is the joint command(s) out. A cycle **misses its deadline** when

    busy_k = end_k - s_k > P          (sample in at the start -> command out took > one period)
    or  |s_k - s_(k-1) - P| > P       (start-to-start jitter above one period)

with P the period, end_k the stamp of the commands out: the last stamp, or the one named by
``command`` when work that does not change this cycle's commands follows them (the pipeline's
``account``: tracking, clamps for the next cycle, counters). That work is in ``work_us``
(start -> last stamp); it must fit the period too, or the next start is late (the jitter
criterion) — ``work_over_period`` counts the cycles where it did not. The report gives the misses, their fraction, busy p50 / p99 / p99.9 / max, the
start jitter's, and the stage breakdown of the worst cycle (the one with the largest busy time),
copied out of the ring when it happens, plus the last ``ring`` cycles' rows for inspection.
Pushing a cycle writes a few preallocated slots: no allocation in the loop.
"""

from __future__ import annotations

import numpy as np


def _pcts_us(x_ns: np.ndarray) -> dict:
    if x_ns.size == 0:
        return {"p50": None, "p99": None, "p999": None, "max": None, "n": 0}
    x = x_ns.astype(np.float64) * 1e-3
    p = np.percentile(x, [50, 99, 99.9])
    return {"p50": float(p[0]), "p99": float(p[1]), "p999": float(p[2]), "max": float(x.max()),
            "n": int(x.size)}


class CycleTrace:
    """Deadline misses and per-stage timing of a loop of period ``period`` s.

    stages: names of the stamps after the start (the last one = command out). n: cycles kept
    for the percentiles (a ring: the last n). ring: cycles whose full rows are kept.
    Use: ``start(t)``, ``mark(j, t)`` for each stage j (0-based), ``end()`` (the last mark is the
    end); all times ``perf_counter_ns``.
    """

    def __init__(self, period: float, stages, n: int = 1 << 17, ring: int = 4096,
                 command: str | None = None):
        self.period_ns = int(round(period * 1e9))
        self.stages = tuple(stages)
        # the stamp that is "commands out" (default the last): its column in a row
        self._cmd = len(self.stages) if command is None else self.stages.index(command) + 1
        self.command = self.stages[self._cmd - 1]
        self.work = np.zeros(n, np.int64)
        self.work_over = 0
        self.rows = np.zeros((ring, len(self.stages) + 1), np.int64)
        self.busy = np.zeros(n, np.int64)
        self.jitter = np.zeros(n, np.int64)
        self.worst = np.zeros(len(self.stages) + 1, np.int64)
        self.worst_busy = -1
        self.worst_index = -1
        self.worst_jitter = 0
        self.count = 0
        self.misses = 0
        self.busy_misses = 0
        self.jitter_misses = 0
        self._row = self.rows[0]
        self._prev_start = None

    def start(self, t_ns: int) -> None:
        self._row = self.rows[self.count % self.rows.shape[0]]
        self._row[0] = t_ns

    def mark(self, j: int, t_ns: int) -> None:
        self._row[j + 1] = t_ns

    def end(self) -> bool:
        """Close the cycle (after its last mark); True if it missed its deadline."""
        row, P = self._row, self.period_ns
        s = int(row[0])
        busy = int(row[self._cmd]) - s
        work = int(row[-1]) - s
        jit = 0 if self._prev_start is None else s - self._prev_start - P
        self._prev_start = s
        k = self.count % self.busy.size
        self.busy[k] = busy
        self.work[k] = work
        self.work_over += work > P
        self.jitter[k] = jit
        miss_b, miss_j = busy > P, abs(jit) > P
        self.busy_misses += miss_b
        self.jitter_misses += miss_j
        miss = miss_b or miss_j
        self.misses += miss
        if busy > self.worst_busy:
            self.worst_busy = busy
            self.worst[:] = row
            self.worst_index = self.count
            self.worst_jitter = jit
        self.count += 1
        return miss

    def report(self) -> dict:
        n = min(self.count, self.busy.size)
        out = {"period_us": self.period_ns * 1e-3, "cycles": self.count,
               "deadline_misses": int(self.misses),
               "deadline_miss_fraction": (self.misses / self.count) if self.count else None,
               "busy_misses": int(self.busy_misses), "jitter_misses": int(self.jitter_misses),
               "cycle_us": _pcts_us(self.busy[:n]),
               "command_after": self.command,
               "start_jitter_us": _pcts_us(np.abs(self.jitter[:n])),
               "miss_definition": f"busy (cycle start -> commands out, after "
                                  f"'{self.command}') > period, or "
                                  "|start-to-start - period| > period"}
        if self._cmd < len(self.stages):
            out["work_us"] = _pcts_us(self.work[:n])
            out["work_over_period"] = int(self.work_over)
        if self.worst_index >= 0:
            w = self.worst
            out["worst_cycle"] = {
                "index": int(self.worst_index), "busy_us": self.worst_busy * 1e-3,
                "start_jitter_us": self.worst_jitter * 1e-3,
                "stages_us": {name: float(w[j + 1] - w[j]) * 1e-3
                              for j, name in enumerate(self.stages)}}
        return out

    def last_rows_us(self) -> np.ndarray:
        """The ring's rows, oldest first, as stage durations (us): (m, len(stages))."""
        m = min(self.count, self.rows.shape[0])
        k = self.count % self.rows.shape[0]
        rows = np.concatenate([self.rows[k:], self.rows[:k]])[-m:] if m else self.rows[:0]
        return np.diff(rows, axis=1) * 1e-3

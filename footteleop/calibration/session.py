"""The guided calibration session (paper section V-A, data set 1): cues, labels, recording.

Streaming, one sample at a time (:meth:`CalibrationSession.step`):

1. **tare**: f0 = mean of the first 0.5 s rest window (``signal.Tare``; eq. ICA's f_0);
2. **movements**: the cue plan (schedule.py: F, B, L, R, TU, TD, LT, RT x 3) is walked *paced by
   the foot*: the activity ``a = max_i |MA(f)_i - f0_i|`` (N; MA = ``smooth_s`` moving average)
   crossing ``onset_n`` starts movement k, falling below ``release_n`` for ``min_rest_s`` ends
   it (hysteresis). Samples from onset to end carry movement k's code and trial, the rest
   ``home``. An excursion shorter than ``min_move_s`` is a bump, not a movement (k stays).
3. **done** after the 24th movement returned home.

Why paced by the foot and not by the clock: a person (or a virtual subject with its own timing
jitter) drifts from a fixed timeline by seconds over 24 movements; a timed label would then
mislabel whole movements. The nominal timing still drives the cues (go, hold 1 s, return, rest).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..directions import HOME
from ..errors import CalibrationError  # noqa: F401  (re-exported)
from ..recording import Recording
from .schedule import DIRECTION_NAMES, Timing, cue_plan


@dataclass
class DetectorConfig:
    """Movement detection on the tared forces (N, s)."""

    onset_n: float = 0.8
    release_n: float = 0.5
    smooth_s: float = 0.02
    min_rest_s: float = 0.05
    min_move_s: float = 0.15


class MovementDetector:
    """``step(t, forces, f0) -> "" | "onset" | "end" | "bump"`` with hysteresis (module doc)."""

    def __init__(self, fs: float, config: DetectorConfig | None = None):
        self.c = config or DetectorConfig()
        self.n = max(1, int(round(self.c.smooth_s * fs)))
        self._buf = np.zeros((self.n, 8))
        self._k = 0
        self._filled = 0
        self.moving = False
        self.onset_t = math.nan
        self._below_since: float | None = None
        self.activity = 0.0

    def step(self, t: float, forces, f0) -> str:
        self._buf[self._k] = forces
        self._k = (self._k + 1) % self.n
        self._filled = min(self._filled + 1, self.n)
        a = float(np.abs(self._buf[: self._filled].mean(axis=0) - f0).max())
        self.activity = a
        c = self.c
        if not self.moving:
            if a > c.onset_n:
                self.moving = True
                self.onset_t = t
                self._below_since = None
                return "onset"
            return ""
        if a < c.release_n:
            if self._below_since is None:
                self._below_since = t
            if t - self._below_since >= c.min_rest_s:
                self.moving = False
                dur = self._below_since - self.onset_t
                return "end" if dur >= c.min_move_s else "bump"
        else:
            self._below_since = None
        return ""


@dataclass
class Cue:
    """What the operator is told now. phase: tare | rest | go | hold | return | done."""

    phase: str
    text: str
    k: int          # movements done
    n: int          # movements in the plan
    code: str = ""
    trial: int = 0


class CalibrationSession:
    """Guided single-direction session at sample rate ``fs`` (Hz); see the module docstring.

    ``step(t, forces) -> (label, trial, Cue)``: t device time (s), forces (8,) N raw. The label
    and trial are this sample's (``home``/0 at rest). ``recording()`` -> labelled Recording of
    everything stepped so far (block ``single1``).
    """

    def __init__(self, fs: float, block: str = "single1", timing: Timing | None = None,
                 detector: DetectorConfig | None = None, meta: dict | None = None,
                 protocol: str = "v1"):
        from ..signal import Tare

        if not fs > 0:
            raise CalibrationError(f"calibration: sample rate must be > 0 Hz, got {fs}")
        self.fs = float(fs)
        self.block = block
        self.timing = timing or Timing.protocol()
        self.protocol = protocol
        self.plan = cue_plan(block, self.timing, protocol)
        self.tare = Tare.for_rate(self.fs, 0.5)
        self.detector = MovementDetector(self.fs, detector)
        self.meta = dict(meta or {})
        self.k = 0
        self.f0: np.ndarray | None = None
        self.bumps = 0
        self.early = 0              # movements started before the GO cue
        self._t_rest: float | None = None
        self._t: list[float] = []
        self._f: list[np.ndarray] = []
        self._lab: list[str] = []
        self._tr: list[int] = []
        self._blk: list[str] = []
        self.movements: list[tuple[str, int, float, float]] = []   # code, trial, onset, end

    @property
    def done(self) -> bool:
        return self.k >= len(self.plan)

    def step(self, t: float, forces) -> tuple[str, int, Cue]:
        forces = np.asarray(forces, float)
        label, trial, blk = HOME, 0, None
        if self.f0 is None:
            self.tare.step(forces)
            if self.tare.ready:
                self.f0 = self.tare.home
                self._t_rest = t
        elif not self.done:
            mv = self.plan[self.k]
            ev = self.detector.step(t, forces, self.f0)
            if ev == "onset" and self._t_rest is not None and t - self._t_rest < self.timing.rest:
                self.early += 1
            if self.detector.moving or ev in ("end", "bump"):
                label, trial, blk = mv.code, mv.trial, mv.block
            if ev == "end":
                self.movements.append((mv.code, mv.trial, self.detector.onset_t, t))
                self.k += 1
                self._t_rest = t
            elif ev == "bump":
                self.bumps += 1
                self._t_rest = t
        self._t.append(float(t))
        self._f.append(forces.copy())
        self._lab.append(label)
        self._tr.append(trial)
        # a movement's samples carry its block; a rest, the block of the movement it precedes
        # (so that every block starts with its own rest: its tare in the fit)
        self._blk.append(blk if blk is not None else self.plan[min(self.k, len(self.plan) - 1)].block)
        return label, trial, self.cue(t)

    def cue(self, t: float) -> Cue:
        n = len(self.plan)
        if self.f0 is None:
            return Cue("tare", "hold the foot still at home (taring)", 0, n)
        if self.done:
            return Cue("done", "done: rest the foot", n, n)
        mv = self.plan[self.k]
        what = f"{DIRECTION_NAMES.get(mv.code, mv.code)} ({mv.code}), trial {mv.trial} of 3"
        d = self.detector
        if not d.moving:
            if self._t_rest is not None and t - self._t_rest < self.timing.rest:
                return Cue("rest", f"rest at home; next: {what}", self.k, n, mv.code, mv.trial)
            return Cue("go", f"GO: {what}, to the boundary", self.k, n, mv.code, mv.trial)
        since = t - d.onset_t
        if since < self.timing.t_out:
            return Cue("go", f"GO: {what}, to the boundary", self.k, n, mv.code, mv.trial)
        if since < self.timing.t_out + self.timing.hold:
            return Cue("hold", f"HOLD {mv.code} at the boundary", self.k, n, mv.code, mv.trial)
        return Cue("return", "RETURN home", self.k, n, mv.code, mv.trial)

    def recording(self) -> Recording:
        """Everything stepped so far, labelled (block, trial, target)."""
        n = len(self._t)
        meta = {"sample_rate_hz": f"{self.fs:g}", **self.meta}
        return Recording(np.array(self._t), np.array(self._f).reshape(n, 8),
                         np.array(self._blk, dtype=object), np.array(self._tr, int),
                         np.array(self._lab, dtype=object), meta)


def decimate(rec: Recording, fs_out: float = 50.0) -> Recording:
    """Block means of k = round(fs / fs_out) samples (anti-aliased), labels of each block's
    middle sample; the mapping is memoryless, so a fit at the paper's 50 Hz is the same fit."""
    fs = rec.sample_rate_hz
    k = max(1, int(round(fs / fs_out)))
    if k == 1:
        return rec
    m = (len(rec) // k) * k
    F = rec.forces[:m].reshape(-1, k, 8).mean(axis=1)
    mid = np.arange(k // 2, m, k)
    meta = dict(rec.meta, sample_rate_hz=f"{fs / k:g}")
    return Recording(rec.t[:m:k], F, rec.block[mid], rec.trial[mid], rec.target[mid], meta)


def fit_session(rec: Recording, mapping: str | None = None, device=None, fs_fit: float = 50.0,
                protocol: str | None = None):
    """The subject model (default mapping) fitted on a session recording, decimated to
    ``fs_fit`` Hz (the paper's rate) for the fit; ``protocol``: the mapping's own by default
    (a v2 mapping on a v1 session has no diagonals and says protocol v1)."""
    from ..mapping import DEFAULT_MAPPING, fit_mapping

    codes = set(rec.target) - {HOME}
    if len(codes) < 8:
        raise CalibrationError(f"calibration: only {len(codes)} of 8 directions recorded; "
                               "repeat the session")
    return fit_mapping(mapping or DEFAULT_MAPPING, decimate(rec, fs_fit), device, protocol)

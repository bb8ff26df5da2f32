"""The one interface every live source implements: :class:`InputSource` yields :class:`Sample`.

A source is opened by URI (see :func:`footteleop.input.open_input`), connected, read with a
timeout, and disconnected; it keeps :class:`InputStats` of what it received and what it dropped.
Bad input never raises and never yields a sample: it is counted under a reason and dropped.
"""

from __future__ import annotations

import abc
import time
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

#: Load cells on the foot interface: f1..f6 compression springs, f7 sole, f8 heel.
N_CHANNELS = 8

#: Sequence numbers and device times (us) are unsigned 32-bit on the wire and wrap around.
U32 = 1 << 32
HALF_U32 = 1 << 31


@dataclass(frozen=True)
class Sample:
    """One reading of the eight load cells.

    seq: device sequence number, unwrapped (keeps counting past 2**32 - 1).
    t_device: device clock, s (unwrapped microsecond counter / 1e6, since device start).
    t_host: ``time.perf_counter()`` when the host received the bytes, s.
    forces: (8,) float64 raw readings f1..f8, N (pretension included, ~5.6 N on f1..f6 at rest).
    """

    seq: int
    t_device: float
    t_host: float
    forces: np.ndarray


@dataclass
class InputStats:
    """What a source received and dropped.

    received: valid samples handed out. rejected: frames/lines/datagrams dropped, any reason.
    lost: samples missing from sequence gaps (a late one that arrives is also counted reordered).
    duplicated / reordered: sequence numbers seen before / older than the newest.
    restarts: the device restarted its sequence (a big backward jump); tracking starts afresh.
    reconnects: transport reopened after an unplug. reasons: rejected count by reason.
    """

    received: int = 0
    rejected: int = 0
    lost: int = 0
    duplicated: int = 0
    reordered: int = 0
    restarts: int = 0
    reconnects: int = 0
    reasons: Counter = field(default_factory=Counter)

    def reject(self, reason: str, n: int = 1) -> None:
        self.rejected += n
        self.reasons[reason] += n

    def as_dict(self) -> dict:
        d = {k: getattr(self, k) for k in
             ("received", "rejected", "lost", "duplicated", "reordered", "restarts", "reconnects")}
        d["reasons"] = dict(self.reasons)
        return d


@dataclass(frozen=True)
class Frame:
    """A decoded wire frame before sequence tracking: raw u32 seq and u32 device microseconds."""

    seq: int
    t_us: int
    forces: np.ndarray


class SequenceTracker:
    """Turns decoded frames into samples: loss, duplicates, reordering, wrap-around, unwrapping.

    With ``d = (seq - last) mod 2**32``: ``d == 1`` is the next sample, ``1 < d < 2**31`` a gap of
    ``d - 1`` lost samples, ``d == 0`` a duplicate; a backward step of at most ``window`` is a
    duplicate if that number was already seen, else a late (reordered) sample, both dropped; a
    larger backward step is a device restart (tracking starts afresh, the sample is kept).
    Device time ``t_us`` (u32 microseconds) is unwrapped the same way: forward steps below 2**31
    advance the clock, so a device that runs past 71.6 min keeps a monotonic ``t_device``.
    """

    def __init__(self, stats: InputStats, window: int = 64):
        self.stats = stats
        self.window = window
        self.reset()

    def reset(self) -> None:
        self._last: int | None = None   # raw u32 seq of the newest accepted frame
        self._seq = 0                   # its unwrapped value
        self._seen = 0                  # bit i set: seq (last - i) was received
        self._t_last = 0
        self._t_us = 0                  # unwrapped device microseconds

    def accept(self, frame: Frame, t_host: float) -> Sample | None:
        st = self.stats
        if self._last is not None:
            d = (frame.seq - self._last) % U32
            if d == 0:
                st.duplicated += 1
                st.reject("duplicated")
                return None
            if d >= HALF_U32:
                back = U32 - d
                if back <= self.window:
                    if back < 64 and (self._seen >> back) & 1:
                        st.duplicated += 1
                        st.reject("duplicated")
                    else:
                        st.reordered += 1
                        st.reject("reordered")
                        if back < 64:
                            self._seen |= 1 << back
                    return None
                st.restarts += 1
                self.reset()
            else:
                st.lost += d - 1
                self._seq += d
                self._seen = ((self._seen << d) | 1) & ((1 << 64) - 1)
                self._t_us += (frame.t_us - self._t_last) % U32
        if self._last is None:
            self._seq = frame.seq
            self._seen = 1
            self._t_us = frame.t_us
        self._last = frame.seq
        self._t_last = frame.t_us
        st.received += 1
        return Sample(self._seq, self._t_us * 1e-6, t_host, frame.forces)


class InputSource(abc.ABC):
    """A live stream of :class:`Sample` (lerobot-teleoperator style: connect, read, disconnect).

    ``read(timeout)`` returns the next valid sample, or None when none arrived within ``timeout``
    seconds; it never raises on bad data (see :attr:`stats`). Use as a context manager.
    """

    def __init__(self, uri: str):
        self.uri = uri
        self.stats = InputStats()
        self._tracker = SequenceTracker(self.stats)

    @property
    @abc.abstractmethod
    def is_connected(self) -> bool: ...

    @abc.abstractmethod
    def connect(self) -> None: ...

    @abc.abstractmethod
    def read(self, timeout: float) -> Sample | None: ...

    @abc.abstractmethod
    def disconnect(self) -> None: ...

    def __enter__(self) -> "InputSource":
        if not self.is_connected:
            self.connect()
        return self

    def __exit__(self, *exc) -> None:
        self.disconnect()

    def __iter__(self):
        """Samples until the source is exhausted (replay) or, live, forever."""
        while True:
            s = self.read(timeout=0.1)
            if s is not None:
                yield s
            elif getattr(self, "exhausted", False):
                return

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.uri!r})"


def now() -> float:
    """Host receive time, s (the one clock used for t_host everywhere)."""
    return time.perf_counter()

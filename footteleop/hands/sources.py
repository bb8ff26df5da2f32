"""Hand-arm pose sources (see the package docstring for the coordinates)."""

from __future__ import annotations

import csv
import json
import math
import socket
from abc import ABC, abstractmethod
from pathlib import Path

import numpy as np

from ..errors import InputError

ARMS = ("left", "right")


class HandSource(ABC):
    """Target RCM offsets for the hand arms: ``poses(t) -> {arm: (4,) array}``."""

    arms: tuple[str, ...] = ARMS

    @abstractmethod
    def poses(self, t: float) -> dict[str, np.ndarray]:
        """Offsets (pan, tilt, insertion, roll) from each arm's home at time t (s)."""

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release resources (sockets, files)."""


class ScriptedHands(HandSource):
    """A suturing-like bimanual pattern.

    Each tip traces a small ellipse in pan/tilt (the needle's arc) while the shaft rolls to drive
    the needle and the insertion breathes in and out; the right hand leads, the left follows half
    a period later (hand-over of the needle). Amplitudes are small so that every pose stays well
    inside the arms' joint limits.
    """

    def __init__(self, period: float = 4.0, pan: float = 0.06, tilt: float = 0.04,
                 insertion: float = 0.015, roll: float = 0.5, ramp: float = 1.0):
        if period <= 0:
            raise InputError(f"scripted hands: period must be > 0 s, got {period}")
        self.period, self.amp = period, np.array([pan, tilt, insertion, roll])
        self.ramp = ramp  # s: start from home with a smooth ramp, so nothing jumps at t = 0

    def poses(self, t: float) -> dict[str, np.ndarray]:
        w = 2.0 * math.pi / self.period
        g = 1.0 if t >= self.ramp else 0.5 - 0.5 * math.cos(math.pi * max(t, 0.0) / self.ramp)
        out = {}
        for arm, phase in (("right", 0.0), ("left", math.pi)):
            a = w * t + phase
            shape = np.array([math.sin(a), 1 - math.cos(a), 0.5 * (1 - math.cos(2 * a)), math.sin(a)])
            out[arm] = g * self.amp * shape
        return out


class CsvHands(HandSource):
    """Poses from ``t,arm,pan,tilt,insertion,roll`` rows, held between samples (zero-order)."""

    COLUMNS = ("t", "arm", "pan", "tilt", "insertion", "roll")

    def __init__(self, path: str | Path):
        path = Path(path)
        if not path.is_file():
            raise InputError(f"{path}: hand pose file not found")
        rows: dict[str, list[tuple[float, np.ndarray]]] = {a: [] for a in ARMS}
        try:
            with path.open(newline="") as fh:
                reader = csv.DictReader(line for line in fh if not line.startswith("#"))
                missing = [c for c in self.COLUMNS if c not in (reader.fieldnames or [])]
                if missing:
                    raise InputError(f"{path}: missing column(s) {', '.join(missing)}")
                for i, row in enumerate(reader, start=2):
                    arm = row["arm"]
                    if arm not in rows:
                        raise InputError(f"{path}:{i}: unknown arm {arm!r} (use left or right)")
                    try:
                        vals = np.array([float(row[c]) for c in self.COLUMNS[2:]])
                        t = float(row["t"])
                    except (TypeError, ValueError):
                        raise InputError(f"{path}:{i}: not a number") from None
                    if not (np.all(np.isfinite(vals)) and math.isfinite(t)):
                        raise InputError(f"{path}:{i}: NaN or inf")
                    if rows[arm] and t <= rows[arm][-1][0]:
                        raise InputError(f"{path}:{i}: time not increasing for arm {arm}")
                    rows[arm].append((t, vals))
        except UnicodeDecodeError:
            raise InputError(f"{path}: not a text CSV file") from None
        self._t = {a: np.array([r[0] for r in v]) for a, v in rows.items()}
        self._r = {a: np.array([r[1] for r in v]).reshape(-1, 4) for a, v in rows.items()}
        if all(len(v) == 0 for v in self._t.values()):
            raise InputError(f"{path}: no pose rows")

    def poses(self, t: float) -> dict[str, np.ndarray]:
        out = {}
        for arm in ARMS:
            ts = self._t[arm]
            if len(ts) == 0:
                out[arm] = np.zeros(4)
                continue
            k = int(np.searchsorted(ts, t, side="right")) - 1
            out[arm] = self._r[arm][max(k, 0)].copy() if k >= 0 else np.zeros(4)
        return out


class UdpHands(HandSource):
    """Latest pose per arm from JSON datagrams ``{"arm": ..., "r": [4 numbers]}``.

    Binds to 127.0.0.1 by default. Malformed datagrams are counted in ``rejected`` and dropped.
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 9871):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind((host, port))
        except OSError as exc:
            self.sock.close()
            raise InputError(f"udp hands: cannot bind {host}:{port} ({exc.strerror})") from None
        self.sock.setblocking(False)
        self.latest = {a: np.zeros(4) for a in ARMS}
        self.received = self.rejected = 0

    @property
    def address(self) -> tuple[str, int]:
        return self.sock.getsockname()

    def poses(self, t: float) -> dict[str, np.ndarray]:
        while True:
            try:
                data = self.sock.recv(2048)
            except (BlockingIOError, InterruptedError):
                break
            try:
                msg = json.loads(data)
                arm, r = msg["arm"], np.asarray(msg["r"], dtype=float)
                if arm not in self.latest or r.shape != (4,) or not np.all(np.isfinite(r)):
                    raise ValueError
            except (ValueError, KeyError, TypeError):
                self.rejected += 1
                continue
            self.latest[arm] = r
            self.received += 1
        return {a: v.copy() for a, v in self.latest.items()}

    def close(self) -> None:
        self.sock.close()


def open_hands(spec: str) -> HandSource:
    """``scripted`` | ``csv:PATH`` | ``udp://HOST:PORT``."""
    if spec == "scripted":
        return ScriptedHands()
    if spec.startswith("csv:"):
        return CsvHands(spec[4:])
    if spec.startswith("udp://"):
        host, _, port = spec[6:].rpartition(":")
        try:
            return UdpHands(host or "127.0.0.1", int(port))
        except ValueError:
            raise InputError(f"hand source {spec!r}: port must be a number") from None
    raise InputError(f"unknown hand source {spec!r}: use scripted, csv:PATH or udp://127.0.0.1:PORT")

"""The device emulator: plays forces as the foot interface's firmware would send them.

The forces (a recording at 50 Hz, say) are resampled by linear interpolation to ``rate`` Hz
(:func:`footteleop.input.replay.resample`); frame k goes out at ``epoch + k / rate`` on
``time.perf_counter`` (:class:`~footteleop.input.pacing.RateLimiter`), with ``seq = seq0 + k``
(u32, wraps) and ``t_us`` = the device's microsecond clock at send (u32, wraps), as a
microcontroller's ``micros()`` would read. Because ``perf_counter`` is CLOCK_MONOTONIC on
Linux, a receiver on the same machine gets the send time of a sample as
:meth:`Emulator.send_time` ``(t_device)`` and so the one-way latency.

Every frame carries the emulator's ``session`` id (the wire formats' second form, a random u32
drawn at start, like a firmware's boot id), unless ``session=False`` (version-1 frames).
:meth:`Emulator.restart` (or ``restart_after`` s) simulates a device reboot: ``seq`` and the
clock start over at 0 and a new session id is drawn, so the host sees an explicit restart; with
``session=False`` the host only accepts the new sequence after a silence (``restart_gap`` s
without frames, the reboot time; docs/wire-formats.md).

Targets (``to``): ``udp://HOST:PORT`` (127.0.0.1 if HOST omitted); ``pty`` or
``pty:?format=ascii|binary&link=PATH`` (a pseudo-terminal; its path is :attr:`Emulator.path`);
``serial:///dev/ttyX?baud=921600&format=...`` (an existing port); ``lsl://NAME``.
"""

from __future__ import annotations

import secrets
import threading
import time

import numpy as np

from ..errors import InputError
from .base import U32
from .pacing import RateLimiter
from .replay import resample
from .uri import parse_uri


def open_sink(to: str, rate: float, fmt: str | None = None, link=None):
    from . import sinks

    if to == "pty" or to.startswith("pty:"):
        q = parse_uri("sim:" + to[3:])[3] if to.startswith("pty:") else {}
        return sinks.PtySink(fmt or q.get("format", "binary"), link or q.get("link"))
    scheme, netloc, path, q = _parse_target(to)
    if scheme == "udp":
        from .uri import udp_address

        return sinks.UdpSink(*udp_address(to))
    if scheme == "serial":
        return sinks.SerialSink(path or netloc, int(q.get("baud", 921600)),
                                fmt or q.get("format", "binary"))
    if scheme == "lsl":
        return sinks.LslSink(netloc or path.lstrip("/"), rate)
    raise InputError(f"--to {to!r}: use udp://127.0.0.1:9870, pty, serial:///dev/ttyX or lsl://NAME")


def _parse_target(to: str):
    try:
        return parse_uri(to)
    except InputError:
        raise InputError(f"--to {to!r}: use udp://127.0.0.1:9870, pty, serial:///dev/ttyX "
                         "or lsl://NAME") from None


def _new_session(old: int | None = None) -> int:
    """A random non-zero u32 boot id, different from ``old``."""
    while True:
        s = secrets.randbits(32)
        if s and s != old:
            return s


class Emulator:
    """Stream ``forces`` (n, 8) N sampled at ``t`` (n,) s to ``to`` at ``rate`` Hz in a thread.

    ``duration`` s (default: the whole recording once, or forever with ``loop``); ``seq0`` and
    ``clock0_us`` start the counters (set them near 2**32 to exercise wrap-around). After
    :meth:`start`, :attr:`path` is the pty path for ``to="pty"``. ``sent``, ``dropped`` and
    ``slips`` (pacing restarts after stalls) are counted.
    """

    def __init__(self, t, forces, to: str, rate: float = 1000.0, duration: float | None = None,
                 loop: bool = False, format: str | None = None, link=None, seq0: int = 0,
                 clock0_us: int = 0, spin: float = 0.0005, session: int | bool | None = None,
                 restart_after: float | None = None, restart_gap: float = 0.0):
        if not rate > 0:
            raise InputError(f"emulator rate must be > 0 Hz, got {rate}")
        self.t, self.forces = resample(t, forces, rate)
        self.to, self.rate, self.loop = to, float(rate), loop
        self.duration = duration
        self.format, self.link = format, link
        self.seq0, self.clock0_us, self.spin = seq0, clock0_us, spin
        # session: None -> a random boot id; False -> no session in the frames; int -> that id
        self.with_session = session is not False
        self.session = (int(session) % U32 if isinstance(session, int) and session is not True
                        else _new_session()) if self.with_session else None
        if restart_after is not None and not restart_after > 0:
            raise InputError(f"emulator restart_after must be > 0 s, got {restart_after}")
        self.restart_after = restart_after
        self.restart_gap = float(restart_gap)
        self.restarts = 0
        self._restart = threading.Event()
        self.epoch: float | None = None
        self.sink = None
        self.sent_count = 0
        self.slips = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None

    @property
    def n_frames(self) -> int | None:
        """Frames this run will send (None: until stopped)."""
        n = self.t.size
        if self.duration is not None:
            k = int(round(self.duration * self.rate))
            return k if self.loop else min(k, n)
        return None if self.loop else n

    @property
    def path(self) -> str | None:
        return getattr(self.sink, "path", None)

    @property
    def sent(self) -> int:
        return self.sink.sent if self.sink else 0

    @property
    def dropped(self) -> int:
        return self.sink.dropped if self.sink else 0

    def send_time(self, t_device: float) -> float:
        """perf_counter time at which the frame stamped ``t_device`` (s, unwrapped) was sent."""
        return self.epoch + t_device - self.clock0_us * 1e-6

    def start(self) -> "Emulator":
        self.sink = open_sink(self.to, self.rate, self.format, self.link)
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="footteleop-emulator", daemon=True)
        self._thread.start()
        return self

    def _run(self) -> None:
        try:
            n = self.t.size
            total = self.n_frames
            # a device keeps its own clock: small lags are caught up, only a 0.1 s stall re-anchors
            limiter = RateLimiter(self.rate, spin=self.spin, max_lag=0.1)
            self.epoch = time.perf_counter()
            limiter.start_at(self.epoch)
            k = 0
            seq0, boot, clock0 = self.seq0, self.epoch, self.clock0_us
            restart_at = None if self.restart_after is None else self.epoch + self.restart_after
            j = 0                                     # frames since the last (re)boot
            while not self._stop.is_set() and (total is None or k < total):
                limiter.sleep()
                t_send = time.perf_counter()
                if self._restart.is_set() or (restart_at is not None and t_send >= restart_at):
                    # a reboot: silent for restart_gap, then seq and clock from 0, a new boot id
                    self._restart.clear()
                    restart_at = None
                    if self.restart_gap > 0:
                        time.sleep(self.restart_gap)
                        t_send = time.perf_counter()
                        limiter.start_at(t_send)
                    seq0, boot, clock0, j = 0, t_send, 0, 0
                    if self.with_session:
                        self.session = _new_session(self.session)
                    self.restarts += 1
                t_us = clock0 + int((t_send - boot) * 1e6)
                self.sink.send((seq0 + j) % U32, t_us % U32, self.forces[k % n], t_send,
                               session=self.session)
                k += 1
                j += 1
            self.sent_count = k
            self.slips = limiter.slips
        except BaseException as exc:  # noqa: BLE001 - reported by wait()/stop()
            self.error = exc

    def restart(self) -> None:
        """Simulate a device reboot at the next frame (see the module docstring)."""
        self._restart.set()

    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the run ends (True) or ``timeout`` s pass (False)."""
        if self._thread is not None:
            self._thread.join(timeout)
        return not self.running()

    def stop(self) -> None:
        """Stop sending and close the transport (a pty disappears, as if unplugged)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        if self.sink is not None:
            self.sink.close()
        if self.error is not None:
            err, self.error = self.error, None
            raise err

    def __enter__(self) -> "Emulator":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

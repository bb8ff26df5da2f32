"""Device-side transports for the emulator: where encoded frames go (UDP, pty, serial, LSL).

A sink has ``send(seq, t_us, forces, t_send, session=None)`` and ``close()``, and counts ``sent`` and
``dropped`` (a device never blocks: when the host does not drain the line the frame is lost,
as a UART's would be). Every sink targets 127.0.0.1 unless its URI names another host.
"""

from __future__ import annotations

import os
import socket
import tty
from pathlib import Path

from ..errors import InputError
from .wire import encode_ascii, encode_binary, encode_datagram

SERIAL_FORMATS = {"ascii": encode_ascii, "binary": encode_binary}


def _encoder(fmt: str):
    try:
        return SERIAL_FORMATS[fmt]
    except KeyError:
        raise InputError(f"serial format must be ascii or binary, got {fmt!r}") from None


class UdpSink:
    """Datagrams to (host, port)."""

    def __init__(self, host: str = "127.0.0.1", port: int = 9870):
        self.address = (host or "127.0.0.1", int(port))
        self.sent = self.dropped = 0
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setblocking(False)

    def send(self, seq, t_us, forces, t_send, session=None) -> None:
        try:
            self._sock.sendto(encode_datagram(seq, t_us, forces, session), self.address)
            self.sent += 1
        except OSError:    # buffer full, or ICMP port unreachable reported on a later send
            self.dropped += 1

    def close(self) -> None:
        self._sock.close()


class _ByteSink:
    def __init__(self, fmt: str):
        self.encode = _encoder(fmt)
        self.format = fmt
        self.sent = self.dropped = 0


class PtySink(_ByteSink):
    """A pseudo-terminal pair; the host opens :attr:`path` (or ``link``) as its serial port.

    ``link``: a symlink created (atomically replaced) to point at the slave, so a restarted
    emulator reappears at the same path, like a replugged USB adapter behind a udev rule.
    """

    def __init__(self, fmt: str = "binary", link: str | os.PathLike | None = None):
        super().__init__(fmt)
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)          # no echo, no CR/LF translation: a raw byte pipe
        os.set_blocking(self._master, False)
        self.path = os.ttyname(self._slave)
        self.link = Path(link) if link else None
        if self.link is not None:
            tmp = self.link.with_name(self.link.name + f".{os.getpid()}.tmp")
            tmp.unlink(missing_ok=True)
            os.symlink(self.path, tmp)
            os.replace(tmp, self.link)

    def send(self, seq, t_us, forces, t_send, session=None) -> None:
        data = self.encode(seq, t_us, forces, session=session)
        try:
            n = os.write(self._master, data)
        except BlockingIOError:
            self.dropped += 1
            return
        except OSError:
            self.dropped += 1
            return
        if n == len(data):
            self.sent += 1
        else:                              # the host parser sees a truncated frame, as on a UART
            self.dropped += 1

    def close(self) -> None:
        for fd in (self._master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass


class SerialSink(_ByteSink):
    """An existing serial port (a real adapter, or one end of a socat pair)."""

    def __init__(self, port: str, baud: int = 921600, fmt: str = "binary"):
        super().__init__(fmt)
        import serial

        try:
            self._ser = serial.Serial(port, int(baud), timeout=0, write_timeout=0)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise InputError(f"cannot open serial port {port} for writing ({exc})") from None
        self.path = port

    def send(self, seq, t_us, forces, t_send, session=None) -> None:
        import serial

        data = self.encode(seq, t_us, forces, session=session)
        try:
            n = self._ser.write(data)
        except (serial.SerialException, OSError):
            n = 0
        if n == len(data):
            self.sent += 1
        else:
            self.dropped += 1

    def close(self) -> None:
        self._ser.close()


class LslSink:
    """An LSL outlet ``name``: type "Force", 8 float32 channels f1..f8 (N), timestamps = send
    time on LSL's local_clock (CLOCK_MONOTONIC, as perf_counter)."""

    def __init__(self, name: str, rate: float):
        from .lsl import import_pylsl

        pylsl = import_pylsl()
        info = pylsl.StreamInfo(name, "Force", 8, float(rate), pylsl.cf_float32,
                                f"footteleop-emulator-{name}")
        chans = info.desc().append_child("channels")
        for i in range(1, 9):
            ch = chans.append_child("channel")
            ch.append_child_value("label", f"f{i}")
            ch.append_child_value("unit", "newtons")
        self._outlet = pylsl.StreamOutlet(info)
        self.name = name
        self.sent = self.dropped = 0

    def have_consumers(self) -> bool:
        return self._outlet.have_consumers()

    def send(self, seq, t_us, forces, t_send, session=None) -> None:
        self._outlet.push_sample([float(v) for v in forces], t_send)
        self.sent += 1

    def close(self) -> None:
        del self._outlet

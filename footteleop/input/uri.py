"""URI -> source: :func:`open_input` is the one entry point for every live input."""

from __future__ import annotations

from urllib.parse import parse_qsl, unquote, urlsplit

from ..errors import InputError
from .base import InputSource

SCHEMES = ("replay", "sim", "serial", "udp", "lsl")


def parse_uri(uri: str) -> tuple[str, str, str, dict[str, str]]:
    """(scheme, netloc, path, query options) of an input URI; InputError if malformed."""
    u = urlsplit(uri)
    if u.scheme not in SCHEMES:
        raise InputError(f"{uri!r}: unknown input; use one of "
                         "replay:PATH, sim:, serial:///dev/ttyUSB0, udp://127.0.0.1:9870, lsl://NAME")
    try:
        opts = dict(parse_qsl(u.query, keep_blank_values=True, strict_parsing=bool(u.query)))
    except ValueError:
        raise InputError(f"{uri!r}: malformed options {u.query!r}; use ?key=value&key=value") from None
    return u.scheme, unquote(u.netloc), unquote(u.path), opts


def _bool(v) -> bool:
    return str(v).lower() in ("1", "true", "yes", "on")


def open_input(uri: str, **opts) -> InputSource:
    """The source for ``uri`` (not yet connected: use ``with open_input(uri) as src``).

    Keyword options override the URI's query options (e.g. ``rate=``, ``baud=``, ``format=``).
    """
    scheme, netloc, path, q = parse_uri(uri)
    q.update(opts)
    try:
        if scheme == "replay":
            from .replay import ReplaySource

            target = netloc + path
            if not target:
                raise InputError(f"{uri!r}: no recording; use replay:subject09.csv or replay:PATH")
            return ReplaySource.from_path(uri, target, rate=q.pop("rate", "realtime"),
                                          resample_hz=_num(q.pop("resample", None), uri),
                                          loop=_bool(q.pop("loop", False)), **q)
        if scheme == "sim":
            from .sim import open_sim

            return open_sim(uri, netloc + path, **q)
        if scheme == "serial":
            from .serial_source import SerialSource

            port = path or netloc
            if not port:
                raise InputError(f"{uri!r}: no port; use serial:///dev/ttyUSB0?baud=921600")
            return SerialSource(uri, port, baud=int(q.pop("baud", 921600)),
                                format=q.pop("format", "ascii"), **q)
        if scheme == "udp":
            from .udp import DEFAULT_PORT, UdpSource

            u = urlsplit(uri)
            return UdpSource(uri, host=u.hostname or "127.0.0.1",
                             port=u.port if u.port is not None else DEFAULT_PORT, **q)
        from .lsl import LslSource

        return LslSource(uri, netloc or path.lstrip("/"), **q)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{uri!r}: bad option ({exc})") from None


def _num(v, uri: str) -> float | None:
    if v in (None, ""):
        return None
    try:
        return float(v)
    except ValueError:
        raise InputError(f"{uri!r}: expected a number in Hz, got {v!r}") from None

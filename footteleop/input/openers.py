"""The built-in URI schemes: one opener per scheme, registered as ``footteleop.inputs`` entry points.

An opener is called ``opener(uri, **options)`` (the URI's ``?key=value`` options, updated by
:func:`~footteleop.input.open_input`'s keyword options) and returns an unconnected
:class:`~footteleop.input.InputSource`. Each checks its options strictly: an unknown key or a
value that is not what the key needs is an :class:`~footteleop.errors.InputError` naming the URI
and what to write. A third-party scheme registers a class (or a factory) the same way
(docs/api.md).
"""

from __future__ import annotations

from ..errors import InputError
from .uri import check_options, opt_bool, opt_num, parse_uri, split_uri, udp_address


def open_replay(uri: str, **opts):
    """``replay:PATH[?rate=realtime|fast|HZ][&resample=HZ][&loop=1][&stream=NAME]``; PATH is a
    recording CSV (bare names find the shipped cohort) or a LabRecorder XDF file."""
    from .replay import ReplaySource
    from .xdf import is_xdf, load_xdf_forces

    _, netloc, path, q = split_uri(uri, opts)
    target = netloc + path
    if not target:
        raise InputError(f"{uri!r}: no recording; write replay:subject09.csv or replay:PATH")
    keys = ("rate", "resample", "loop") + (("stream",) if is_xdf(target) else ())
    check_options(uri, q, keys)
    rate = _rate(uri, q.get("rate", "realtime"))
    kw = dict(rate=rate, resample_hz=opt_num(uri, q, "resample", "Hz", "resample=1000"),
              loop=opt_bool(uri, q, "loop"))
    if is_xdf(target):
        t, f, meta = load_xdf_forces(target, q.get("stream") or None)
        src = ReplaySource(uri, t, f, **kw)
        src.meta = meta
        return src
    return ReplaySource.from_path(uri, target, **kw)


def open_sim(uri: str, **opts):
    """``sim:[SUBJECT][?seed=N&rate=realtime|fast|HZ&resample=HZ&loop=1]`` (synthetic)."""
    from .sim import open_sim as _open

    _, netloc, path, q = split_uri(uri, opts)
    check_options(uri, q, ("seed", "rate", "resample", "loop"))
    seed = q.get("seed")
    if seed not in (None, ""):
        seed = int(opt_num(uri, q, "seed", "", "seed=7", integer=True))
    _rate(uri, q.get("rate", "realtime"))
    res = opt_num(uri, q, "resample", "Hz", "resample=1000")
    return _open(uri, netloc + path, seed=seed, rate=q.get("rate", "realtime"),
                 resample=res, loop=opt_bool(uri, q, "loop"))


def open_serial(uri: str, **opts):
    """``serial:///dev/ttyUSB0[?baud=921600&format=ascii|binary]``."""
    from .serial_source import SerialSource

    _, netloc, path, q = split_uri(uri, opts)
    check_options(uri, q, ("baud", "format"))
    port = path or netloc
    if not port:
        raise InputError(f"{uri!r}: no port; write serial:///dev/ttyUSB0?baud=921600")
    baud = opt_num(uri, q, "baud", "bit/s", "baud=921600", integer=True)
    fmt = q.get("format", "ascii")
    if fmt not in ("ascii", "binary"):
        raise InputError(f"{uri!r}: format={fmt!r}; write format=ascii or format=binary")
    return SerialSource(uri, port, baud=int(baud if baud is not None else 921600), format=fmt)


def open_udp(uri: str, **opts):
    """``udp://HOST:PORT[?rcvbuf=BYTES]``: host and port are both required."""
    from .udp import UdpSource

    q = split_uri(uri, opts)[3]
    host, port = udp_address(uri)
    check_options(uri, q, ("rcvbuf",))
    kw = {}
    rcvbuf = opt_num(uri, q, "rcvbuf", "bytes", "rcvbuf=1048576", integer=True)
    if rcvbuf is not None:
        kw["rcvbuf"] = int(rcvbuf)
    return UdpSource(uri, host=host, port=port, **kw)


def open_lsl(uri: str, **opts):
    """``lsl://NAME[?resolve_timeout=S]``: the LSL stream of that name (pylsl, extra ``lsl``)."""
    from .lsl import LslSource

    _, netloc, path, q = split_uri(uri, opts)
    check_options(uri, q, ("resolve_timeout",))
    kw = {}
    timeout = opt_num(uri, q, "resolve_timeout", "s", "resolve_timeout=5")
    if timeout is not None:
        kw["resolve_timeout"] = timeout
    return LslSource(uri, netloc or path.lstrip("/"), **kw)


def _rate(uri: str, v):
    if v in ("realtime", "fast", None):
        return v or "realtime"
    try:
        hz = float(v)
    except (TypeError, ValueError):
        raise InputError(f"{uri!r}: rate={v!r}; write rate=realtime, rate=fast or a number "
                         "in Hz (rate=1000)") from None
    if not hz > 0:
        raise InputError(f"{uri!r}: rate={v!r} must be > 0 Hz; write e.g. rate=1000")
    return hz


#: The in-code table of the built-ins (footteleop.registry reads it when the installed metadata
#: has no entry points, e.g. an editable install made from an older checkout).
BUILTIN = {"replay": open_replay, "sim": open_sim, "serial": open_serial, "udp": open_udp,
           "lsl": open_lsl}

__all__ = ["BUILTIN", "open_replay", "open_sim", "open_serial", "open_udp", "open_lsl",
           "parse_uri"]

"""URI -> source: :func:`open_input` is the one entry point for every live input.

Schemes come from the ``footteleop.inputs`` entry points (footteleop.registry): the built-ins
(``replay:``, ``sim:``, ``serial://``, ``udp://``, ``lsl://``, footteleop.input.openers) and any
installed plugin. Parsing is strict: an unknown scheme, a malformed ``udp://HOST:PORT``, an
unknown ``?key`` or a value that is not what its key needs is an InputError naming the URI and
what to write (never a silent default).
"""

from __future__ import annotations

from urllib.parse import parse_qsl, unquote, urlsplit

from ..errors import InputError
from .base import InputSource

#: the built-in schemes (plugins add more: :func:`schemes`)
SCHEMES = ("replay", "sim", "serial", "udp", "lsl")
EXAMPLES = ("replay:PATH, sim:, serial:///dev/ttyUSB0, udp://127.0.0.1:9870, lsl://NAME")


def _plugins():
    from ..registry import INPUTS, plugins
    from .openers import BUILTIN

    return plugins(INPUTS, BUILTIN)


def schemes() -> list[str]:
    """Every scheme open_input knows: the built-ins and the installed plugins'."""
    return list(_plugins())


def parse_uri(uri: str) -> tuple[str, str, str, dict[str, str]]:
    """(scheme, netloc, path, query options) of an input URI; InputError if malformed."""
    if not isinstance(uri, str) or ":" not in uri:
        raise InputError(f"{uri!r}: not an input URI; use one of {EXAMPLES}")
    u = urlsplit(uri)
    known = SCHEMES if u.scheme in SCHEMES else schemes()
    if u.scheme not in known:
        extra = [s for s in known if s not in SCHEMES]
        raise InputError(f"{uri!r}: unknown input scheme {u.scheme!r}; use one of {EXAMPLES}"
                         + (f" (plugins: {', '.join(s + ':' for s in extra)})" if extra else ""))
    try:
        opts = dict(parse_qsl(u.query, keep_blank_values=True, strict_parsing=bool(u.query)))
    except ValueError:
        raise InputError(f"{uri!r}: malformed options {u.query!r}; use ?key=value&key=value") from None
    return u.scheme, unquote(u.netloc), unquote(u.path), opts


def split_uri(uri: str, overrides: dict | None = None):
    """parse_uri with the query options updated by keyword ``overrides`` (open_input's)."""
    scheme, netloc, path, q = parse_uri(uri)
    q.update(overrides or {})
    return scheme, netloc, path, q


def check_options(uri: str, q: dict, allowed) -> None:
    """InputError naming the first option key of ``q`` not in ``allowed``."""
    for k in q:
        if k not in allowed:
            ok = ", ".join(allowed) if allowed else "none"
            raise InputError(f"{uri!r}: unknown option {k!r}; this scheme takes: {ok}")


def opt_num(uri: str, q: dict, key: str, unit: str, example: str, integer: bool = False):
    """q[key] as a number (None when absent or empty); InputError naming key, URI, example."""
    v = q.get(key)
    if v in (None, ""):
        return None
    try:
        x = float(v)
        if integer:
            if x != int(x):
                raise ValueError
            x = int(x)
    except (TypeError, ValueError, OverflowError):
        what = ("an integer" if integer else "a number") + (f" ({unit})" if unit else "")
        raise InputError(f"{uri!r}: {key}={v!r} is not {what}; write e.g. {example}") from None
    if x != x or x in (float("inf"), float("-inf")) or x < 0:
        raise InputError(f"{uri!r}: {key}={v!r} must be a finite number >= 0; write e.g. {example}")
    return x


def opt_bool(uri: str, q: dict, key: str) -> bool:
    v = q.get(key, False)
    if isinstance(v, bool):
        return v
    s = str(v).lower()
    if s in ("1", "true", "yes", "on"):
        return True
    if s in ("", "0", "false", "no", "off"):
        return False
    raise InputError(f"{uri!r}: {key}={v!r}; write {key}=1 or {key}=0")


def udp_address(uri: str) -> tuple[str, int]:
    """(host, port) of ``udp://HOST:PORT``: both required, nothing after the port but ?options."""
    u = urlsplit(uri)
    hint = "write udp://HOST:PORT, e.g. udp://127.0.0.1:9870"
    if not uri.startswith("udp://") or not u.netloc:
        raise InputError(f"{uri!r}: not udp://HOST:PORT (two slashes, then host and port); {hint}")
    if u.path not in ("", "/"):
        raise InputError(f"{uri!r}: unexpected path {u.path!r} after the port; {hint}")
    try:
        port = u.port
    except ValueError:
        raise InputError(f"{uri!r}: the port must be a number 0..65535; {hint}") from None
    if port is None:
        raise InputError(f"{uri!r}: no port; {hint} (port 0 picks a free one)")
    if not u.hostname:
        raise InputError(f"{uri!r}: no host; {hint}")
    return u.hostname, port


def open_input(uri: str, **opts) -> InputSource:
    """The source for ``uri`` (not yet connected: use ``with open_input(uri) as src``).

    Keyword options override the URI's query options (e.g. ``rate=``, ``baud=``, ``format=``).
    The scheme's registered opener (a class or a factory, footteleop.registry) is called as
    ``opener.from_uri(uri, **options)`` when it has ``from_uri``, else ``opener(uri, **options)``.
    """
    scheme, _, _, q = parse_uri(uri)
    q.update(opts)
    plugin = _plugins()[scheme]
    opener = plugin.load()
    make = getattr(opener, "from_uri", opener)
    try:
        src = make(uri, **q)
    except InputError:
        raise
    except TypeError as exc:
        raise InputError(f"{uri!r}: bad option for {scheme}: ({exc}); see the scheme's docs"
                         + ("" if plugin.dist == "footteleop" else f" ({plugin.dist})")) from None
    except ValueError as exc:
        raise InputError(f"{uri!r}: bad option ({exc})") from None
    if not isinstance(src, InputSource):
        raise InputError(f"{uri!r}: the {scheme!r} plugin of {plugin.dist} ({plugin.value}) "
                         f"returned {type(src).__name__}, not an InputSource")
    return src

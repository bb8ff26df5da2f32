"""Input URIs: parsing and option checks (``parse_uri``, ``opt_num``, ``udp_address`` ...).

:func:`footteleop.input.open_input` (input/resolve.py) is the one entry point for every live
input; this module only reads URIs, so the openers (input/openers.py) can use it.

Schemes come from the ``footteleop.inputs`` entry points (footteleop.registry): the built-ins
(``replay:``, ``sim:``, ``serial://``, ``udp://``, ``lsl://``, footteleop.input.openers) and any
installed plugin. Parsing is strict: an unknown scheme, a malformed ``udp://HOST:PORT``, an
unknown ``?key`` or a value that is not what its key needs is an InputError naming the URI and
what to write (never a silent default).
"""

from __future__ import annotations

from urllib.parse import parse_qsl, unquote, urlsplit

from ..errors import InputError

#: the built-in schemes (plugins add more: :func:`schemes`)
SCHEMES = ("replay", "sim", "serial", "udp", "lsl")
EXAMPLES = ("replay:PATH, sim:, serial:///dev/ttyUSB0, udp://127.0.0.1:9870, lsl://NAME")


def schemes() -> list[str]:
    """Every scheme open_input knows: the built-ins and the installed plugins' (by name only:
    the openers are looked up by footteleop.input.resolve, which imports this module)."""
    from ..registry import INPUTS, plugins

    return list(dict.fromkeys([*SCHEMES, *plugins(INPUTS)]))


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

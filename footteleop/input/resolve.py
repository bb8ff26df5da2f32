"""URI -> source: :func:`open_input` is the one entry point for every live input.

The scheme's opener comes from the ``footteleop.inputs`` entry points (footteleop.registry,
with the in-code table of the built-ins, input/openers.py); the URI is read by input/uri.py.
"""

from __future__ import annotations

from ..errors import InputError
from ..registry import INPUTS, plugins
from .base import InputSource
from .openers import BUILTIN
from .uri import parse_uri


def _plugins():
    return plugins(INPUTS, BUILTIN)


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

"""Only the app's own pages may talk to it: an Origin check on viser's websocket.

Every web page the user visits can open ``ws://127.0.0.1:8080``: without a check, any site
could read the GUI state (the demos included) and press the app's buttons. Browsers put the
page's origin in the ``Origin`` header of every websocket handshake and page scripts cannot
change it, so the server accepts a connection only when that origin is one of its own:

- ``http://127.0.0.1:PORT``, ``http://localhost:PORT`` and ``http://[::1]:PORT``;
- ``http://HOST:PORT`` for the ``--host`` the user asked for (and, for a wildcard host such as
  ``0.0.0.0``, this machine's host name and addresses);
- any origin given with ``--allow-origin`` (a reverse proxy, say).

A DNS-rebinding page (``http://evil.example:8080`` resolving to 127.0.0.1) sends its own name
and is refused, as is ``Origin: null`` (sandboxed frames, ``file://`` pages). A client that sends
no ``Origin`` at all is not a web page (a script on this machine, which could read the data
folder anyway) and is let through.

viser has no option for this. :func:`install_origin_guard` registers a connect callback on the
server's websocket layer (``viser.infra.WebsockServer.on_client_connect``); the callback runs
before viser sends the connection a single message and closes a refused one with code 1008
(policy violation), so it never receives state and none of its messages is handled. Reading the
handshake's headers needs the raw connection, which viser keeps in
``WebsockServer._live_connections``: if a viser release renames it, the guard raises at start-up
instead of running unguarded (and ``tests/app/test_security.py`` fails).
"""

from __future__ import annotations

import asyncio
import ipaddress
import socket
import sys
from collections.abc import Iterable
from typing import Any
from urllib.parse import urlsplit

#: Close code sent to a refused connection (RFC 6455: policy violation).
REFUSED_CLOSE_CODE = 1008

_LOOPBACK_NAMES = ("127.0.0.1", "localhost", "[::1]")
_WILDCARD_HOSTS = ("0.0.0.0", "::", "")


def normalise_origin(origin: str) -> str:
    """``scheme://host[:port]`` in lower case, default ports dropped, as browsers send it.

    Raises
    ------
    ValueError
        If ``origin`` is not an ``http(s)://host[:port]`` origin.
    """
    parts = urlsplit(origin.strip())
    if parts.scheme not in ("http", "https") or not parts.hostname or parts.path not in ("", "/"):
        raise ValueError(f"not an origin (expected http://host:port): {origin!r}")
    host = parts.hostname.lower()
    if ":" in host:
        host = f"[{host}]"
    default = {"http": 80, "https": 443}[parts.scheme]
    port = parts.port
    return f"{parts.scheme}://{host}" + ("" if port in (None, default) else f":{port}")


def is_loopback_host(host: str) -> bool:
    """Whether ``host`` (an address or a name) only listens on this machine."""
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        pass
    try:
        infos = socket.getaddrinfo(host, None)
    except OSError:
        return False
    return bool(infos) and all(ipaddress.ip_address(info[4][0]).is_loopback for info in infos)


def allowed_origins(host: str, port: int, extra: Iterable[str] = ()) -> frozenset[str]:
    """The origins of the app's own pages when it serves ``host:port``.

    Parameters
    ----------
    host : str
        The interface the server listens on (``--host``).
    port : int
        The port it actually bound.
    extra : iterable of str
        More origins to accept (``--allow-origin``), e.g. ``https://robots.example.org``.
    """
    names = set(_LOOPBACK_NAMES)
    if host in _WILDCARD_HOSTS:
        hostname = socket.gethostname()
        names.add(hostname)
        try:
            names.update(socket.gethostbyname_ex(hostname)[2])
        except OSError:
            pass
    else:
        names.add(host)
    origins = set()
    for name in names:
        if ":" in name and not name.startswith("["):
            name = f"[{name}]"
        origins.add(normalise_origin(f"http://{name}:{port}"))
    origins.update(normalise_origin(o) for o in extra)
    return frozenset(origins)


def origin_allowed(origin: str | None, allowed: frozenset[str]) -> bool:
    """Whether a handshake with this ``Origin`` header may connect (None: no header)."""
    if origin is None:
        return True
    try:
        return normalise_origin(origin) in allowed
    except ValueError:
        return False  # "null" and anything malformed


def install_origin_guard(server: Any, allowed: frozenset[str], *, log: Any = None) -> None:
    """Refuse websocket connections of ``server`` (a ``viser.ViserServer``) from other origins.

    Parameters
    ----------
    server : viser.ViserServer
    allowed : frozenset of str
        From :func:`allowed_origins`.
    log : callable, optional
        Called with a one-line message for each refused connection (default: stderr).

    Raises
    ------
    RuntimeError
        If this viser version does not expose what the guard needs.
    """
    ws = getattr(server, "_websock_server", None)
    live = getattr(ws, "_live_connections", None)
    if ws is None or not isinstance(live, dict) or not hasattr(ws, "on_client_connect"):
        raise RuntimeError(
            "this viser version does not expose its websocket connections; refusing to serve "
            "without the Origin check (see app/teaching/origin.py)"
        )
    say = log or (lambda msg: print(msg, file=sys.stderr, flush=True))

    def origin_of(connection: Any) -> str | None:
        request = getattr(connection, "request", None)
        return None if request is None else request.headers.get("Origin")

    async def check(client: Any) -> None:
        connection = live.get(client.client_id)
        if connection is None:
            return
        origin = origin_of(connection)
        if not origin_allowed(origin, allowed):
            say(f"sdsrm-app: refused a connection from origin {origin!r} (not this app's page)")
            await connection.close(REFUSED_CLOSE_CODE, "origin not allowed")

    ws.on_client_connect(check)
    # Connections opened before the guard was installed are checked now.
    loop = getattr(ws, "_background_event_loop", None)
    for connection in list(live.values()):
        if not origin_allowed(origin_of(connection), allowed) and loop is not None:
            asyncio.run_coroutine_threadsafe(connection.close(REFUSED_CLOSE_CODE, "origin not allowed"), loop)

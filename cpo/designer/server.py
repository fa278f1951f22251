"""The designer's server guard: the run's token in the page's URL or cookie, the
websocket only from the designer's own origin, a port that is free."""

from __future__ import annotations

import contextlib
import secrets

from cpo.core.errors import InputError

COOKIE = "cpo_designer"


def _admitted(request, token: str, port: int) -> str | None:
    """Why a request to the designer is refused (None: admitted). The page needs the run's
    token in its URL (?token=) or in the cookie set with the page; the websocket needs the
    cookie and an Origin of the designer's own address."""
    from http.cookies import SimpleCookie
    from urllib.parse import parse_qs, urlsplit

    cookie = SimpleCookie()
    with contextlib.suppress(Exception):
        cookie.load(request.headers.get("Cookie", ""))
    has_cookie = COOKIE in cookie and secrets.compare_digest(cookie[COOKIE].value, token)
    if request.headers.get("Upgrade", "").lower() == "websocket":
        origin = request.headers.get("Origin", "")
        if origin not in (f"http://127.0.0.1:{port}", f"http://localhost:{port}"):
            return f"websocket from origin {origin or '(none)'!r}"
        return None if has_cookie else "websocket without the run's token"
    given = parse_qs(urlsplit(request.path).query).get("token", [""])[0]
    if has_cookie or (given and secrets.compare_digest(given, token)):
        return None
    return "page without the run's token"


@contextlib.contextmanager
def _guarded_serve(token: str):
    """While viser starts its server, wrap its request hook with :func:`_admitted` (viser
    1.1 has no hook of its own for this): refused requests get 403, admitted pages set the
    token's cookie (HttpOnly, SameSite=Strict) for the websocket that follows."""
    import http

    import websockets.asyncio.server as wss
    from websockets.datastructures import Headers
    from websockets.http11 import Response

    original = wss.serve

    def serve(handler, host, port, *args, process_request=None, **kwargs):
        def guard(connection, request):
            why = _admitted(request, token, connection.local_address[1])
            if why is not None:
                body = f"cpo designer: refused ({why}); open the address cpo design printed\n".encode()
                return Response(http.HTTPStatus.FORBIDDEN, "Forbidden", Headers({"Content-Type": "text/plain"}), body)
            response = process_request(connection, request) if process_request is not None else None
            if response is not None and request.headers.get("Upgrade", "").lower() != "websocket":
                response.headers["Set-Cookie"] = f"{COOKIE}={token}; HttpOnly; SameSite=Strict; Path=/"
                response.headers["Cache-Control"] = "no-store"
            return response

        return original(handler, host, port, *args, process_request=guard, **kwargs)

    wss.serve = serve
    try:
        yield
    finally:
        wss.serve = original


def _free_port(port: int) -> int:
    """The port to serve on: ``port`` when it is free on 127.0.0.1 (a taken one is an
    error, not silently the next), any free one for 0."""
    import socket

    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise InputError(f"--port: expected a port number 0..65535 (0: any free port), got {port!r}")
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        try:
            sock.bind(("127.0.0.1", port))
        except OSError as e:
            raise InputError(
                f"--port {port}: 127.0.0.1:{port} is in use ({e.strerror or e}); give another port, or --port 0 for "
                "any free one"
            ) from None
        return int(sock.getsockname()[1])

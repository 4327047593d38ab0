"""The studio's HTTP server: the standard library's ``ThreadingHTTPServer`` on 127.0.0.1.

Every request is checked before anything else: the ``Host`` header must name this server
(``127.0.0.1:N`` or ``localhost:N``) and an ``Origin`` header, if any, must be this server's
own (``http://127.0.0.1:N`` or ``http://localhost:N``), which shuts out DNS rebinding and
other sites' pages; every ``/api/*`` request must carry the session token (32 random
URL-safe bytes a run) in ``X-Inbetween-Token``, and the page itself is served only at
``/?token=T``. Refusals are 403 with ``{"error": one line}``. Static files of the page are
served from the package's ``static/`` folder (no token: they hold nothing secret; a path
that leaves the folder is a 404). Bodies over 16 MB are refused (413). An unexpected error
is a 500 with one line, never a traceback.

``GET /api/ws`` upgrades to the WebSocket of live mode and play on the arm (:mod:`._ws`):
the same Host/Origin checks, and the token in the query (``?token=T``: a browser cannot set
a WebSocket's headers) or the header; refused with the same 403 before any upgrade.
"""

from __future__ import annotations

import gc
import mimetypes
import secrets
import socket
import sys
import threading
import webbrowser
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import parse_qs, urlsplit

from inbetween.models.hardware import load_hardware_for

from ._api import Response, Studio, error, handle
from ._live import ArmLink
from ._session import Session, StudioConfig, StudioError
from ._ws import WS_PATH, serve_socket

__all__ = ["PAGE_ROUTES", "STATIC_DIR", "StudioServer", "serve", "start"]

STATIC_DIR = Path(__file__).resolve().parent / "static"
TOKEN_HEADER = "X-Inbetween-Token"
_MAX_BODY = 16 * 1024 * 1024
_TYPES = {".js": "text/javascript", ".mjs": "text/javascript", ".css": "text/css",
          ".html": "text/html", ".json": "application/json", ".svg": "image/svg+xml",
          ".png": "image/png", ".wasm": "application/wasm", ".txt": "text/plain",
          ".map": "application/json"}


_INDEX_PATHS = ("/", "/index.html")
_STATIC_PREFIX = "/static/"
#: the routes outside the JSON API (``_api.ROUTES``), as ``(method, path)``: the page (its
#: token in the query), its static files (any path under ``/static/``), the WebSocket
PAGE_ROUTES: tuple[tuple[str, str], ...] = (
    *(("GET", p) for p in _INDEX_PATHS), ("GET", _STATIC_PREFIX + "{file}"), ("GET", WS_PATH))


class _Handler(BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"
    server_version = "inbetween-studio"
    # only StudioServer builds this handler (typeshed says BaseServer, a mutable attribute,
    # so narrowing it in a subclass is an invariant override for the checker)
    server: StudioServer  # pyright: ignore[reportIncompatibleVariableOverride]
    raw_requestline: bytes  # set by handle_one_request; typeshed does not declare it
    # the response's head and body leave in one segment when the handler flushes, and no
    # segment waits for an acknowledgement (Nagle against delayed ACKs costs 40 ms a request)
    wbufsize = 1 << 16
    disable_nagle_algorithm = True

    # quiet: the command's standard output carries the URL only
    def log_message(self, format: str, *args: object) -> None:  # noqa: A002
        if self.server.verbose:
            sys.stderr.write(f"studio: {self.address_string()} {format % args}\n")

    def send_error(self, code: int, message: str | None = None,
                   explain: str | None = None) -> None:
        """Errors of the request line itself (BaseHTTPRequestHandler's) as one JSON line."""
        self.close_connection = True
        if code == 501:   # a method HTTP does not know: not allowed here either
            code, message = 405, f"method {self.command!r} is not served"
        self._send(error(message or self.responses.get(code, ("error",))[0], code))

    def _send(self, r: Response, head_only: bool = False) -> None:
        self.send_response(r.status)
        self.send_header("Content-Type", r.content_type)
        self.send_header("Content-Length", str(len(r.body)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        self.send_header("Referrer-Policy", "no-referrer")
        for k, v in r.headers.items():
            self.send_header(k, v)
        if self.close_connection:
            self.send_header("Connection", "close")
        self.end_headers()
        if not head_only:
            self.wfile.write(r.body)

    def do_GET(self) -> None:  # noqa: N802 (the standard library's names)
        self._dispatch("GET")

    def do_POST(self) -> None:  # noqa: N802
        self._dispatch("POST")

    def do_PUT(self) -> None:  # noqa: N802
        self._dispatch("PUT")

    def do_DELETE(self) -> None:  # noqa: N802
        self._dispatch("DELETE")

    def do_PATCH(self) -> None:  # noqa: N802
        self._dispatch("PATCH")

    def _refusal(self) -> Response | None:
        """403 for a foreign Host or Origin (DNS rebinding, other sites' pages)."""
        port = self.server.server_port
        host = self.headers.get("Host")
        if host not in (f"127.0.0.1:{port}", f"localhost:{port}"):
            return error(f"refused: Host {host!r} is not this studio "
                         f"(127.0.0.1:{port} or localhost:{port})", 403)
        origin = self.headers.get("Origin")
        if origin is not None and origin not in (f"http://127.0.0.1:{port}",
                                                 f"http://localhost:{port}"):
            return error(f"refused: Origin {origin!r} is not this studio", 403)
        return None

    def _token_ok(self, given: str | None) -> bool:
        return given is not None and secrets.compare_digest(given.encode(),
                                                            self.server.token.encode())

    def _read_body(self) -> bytes | Response:
        if self.headers.get("Transfer-Encoding"):
            self.close_connection = True
            return error("chunked request bodies are not accepted: send Content-Length", 411)
        text = self.headers.get("Content-Length", "0")
        try:
            length = int(text)
        except ValueError:
            self.close_connection = True
            return error(f"Content-Length {text!r} is not a number", 400)
        if length < 0 or length > _MAX_BODY:
            self.close_connection = True
            return error(f"request body of {length} bytes refused (at most {_MAX_BODY})", 413)
        return self.rfile.read(length) if length else b""

    def _dispatch(self, method: str) -> None:
        try:
            if method == "GET" and urlsplit(self.path).path == WS_PATH:
                self._websocket()
                return
            self._send(self._answer(method))
        except (BrokenPipeError, ConnectionResetError):
            self.close_connection = True
        except Exception as e:  # the last guard: one line, never a traceback
            self.close_connection = True
            print(f"studio: {method} {self.path}: {type(e).__name__}: {e}", file=sys.stderr)
            try:
                self._send(error(f"internal error: {type(e).__name__}: {e}", 500))
            except OSError:
                pass

    def _websocket(self) -> None:
        """``GET /api/ws``: refused as any request would be (Host, Origin, token: 403), 426
        without the upgrade; else the socket is served until it closes."""
        self.close_connection = True
        refused = self._refusal()
        if refused is not None:
            self._send(refused)
            return
        given = (parse_qs(urlsplit(self.path).query).get("token") or [None])[-1]
        if not self._token_ok(given if given is not None else self.headers.get(TOKEN_HEADER)):
            self._send(error("refused: missing or wrong session token (the WebSocket's URL "
                             "needs ?token=T, as the page's)", 403))
            return
        if "websocket" not in self.headers.get("Upgrade", "").lower():
            self._send(Response(426, error(f"GET {WS_PATH} is a WebSocket: send the upgrade "
                                           "(Upgrade: websocket)", 426).body,
                                headers={"Upgrade": "websocket"}))
            return
        self.wfile.flush()
        head = self.raw_requestline + b"".join(
            f"{k}: {v}\r\n".encode("latin-1", "replace") for k, v in self.headers.items())
        serve_socket(self.connection, self.rfile, self.server.studio, head + b"\r\n",
                     self.server.sockets)

    def _answer(self, method: str) -> Response:
        refused = self._refusal()
        body = self._read_body()
        if isinstance(body, Response):
            return body
        if refused is not None:
            return refused
        url = urlsplit(self.path)
        path = url.path
        query = parse_qs(url.query, keep_blank_values=True)
        if path.startswith("/api/") or path == "/api":
            if not self._token_ok(self.headers.get(TOKEN_HEADER)):
                return error(f"refused: missing or wrong session token (header "
                             f"{TOKEN_HEADER}; the URL that inbetween studio printed has it)",
                             403)
            return handle(self.server.studio, method, path, query, body)
        if method != "GET":
            return error(f"{method} {path}: only GET is served outside /api", 405)
        if path in _INDEX_PATHS:
            if not self._token_ok((query.get("token") or [None])[-1]):
                return error("refused: open the URL that inbetween studio printed "
                             "(it ends in ?token=...)", 403)
            return _static("index.html")
        if path.startswith(_STATIC_PREFIX):
            return _static(path[len(_STATIC_PREFIX):])
        return error(f"no such page: {path}", 404)


def _static(relative: str) -> Response:
    """A file of the page's folder (404 when missing or outside it)."""
    root = STATIC_DIR.resolve()
    try:
        path = (root / relative).resolve()
        path.relative_to(root)
    except (ValueError, OSError):
        return error(f"no such file: {relative}", 404)
    if not path.is_file():
        return error(f"no such file: /static/{relative}", 404)
    kind = _TYPES.get(path.suffix.lower()) or mimetypes.guess_type(path.name)[0] or \
        "application/octet-stream"
    if kind.startswith("text/") or kind in ("application/json", "image/svg+xml"):
        kind += "; charset=utf-8"
    return Response(200, path.read_bytes(), kind)


class StudioServer(ThreadingHTTPServer):
    """The studio's server on 127.0.0.1 (a thread per request).

    Args:
        studio: the session and the arm's link the API works on.
        port: the TCP port (0: any free one).
        verbose: log each request on standard error.

    Attributes:
        token: the session token (32 random URL-safe bytes).
        url: the page's address with its token, ``http://127.0.0.1:N/?token=T``.
    """

    daemon_threads = True
    allow_reuse_address = True

    def __init__(self, studio: Studio, port: int = 0, verbose: bool = False) -> None:
        self.studio = studio
        self.token = secrets.token_urlsafe(32)
        self.sockets: set = set()     # the open WebSockets, closed when the server stops
        self.verbose = verbose
        self._thread: threading.Thread | None = None
        try:
            super().__init__(("127.0.0.1", port), _Handler)
        except OSError as e:
            raise StudioError(f"cannot listen on 127.0.0.1:{port}: {e.strerror or e}") from None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.server_port}/?token={self.token}"

    def start(self) -> StudioServer:
        """Serve in a background thread; returns the server."""
        self._thread = threading.Thread(target=self.serve_forever, name="studio-http",
                                        daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop serving, leave the arm in its end state, close the socket."""
        if self._thread is not None:
            self.shutdown()
            self._thread.join(timeout=5.0)
        self.close_sockets()
        self.studio.close()
        self.server_close()

    def close_sockets(self) -> None:
        """End every open WebSocket (their threads then finish)."""
        for sock in list(self.sockets):
            try:
                sock.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass


def build(config: StudioConfig) -> Studio:
    """The session of ``config`` and, with a port, the arm's link (its hardware map: the
    config's, else the ``.toml`` beside the arm's MJCF)."""
    session = Session(config)
    link = None
    if config.port is not None:
        arm = session.arm
        if config.hardware is not None:
            hardware = load_hardware_for(arm, config.hardware)
        else:
            beside = Path(arm.mjcf_path).with_suffix(".toml") if arm.mjcf_path else None
            if beside is None or not beside.is_file():
                raise StudioError(f"arm {arm.name} has no hardware map beside its MJCF "
                                  f"({beside}): give one with --hardware MAP.toml")
            hardware = load_hardware_for(arm, beside)
        link = ArmLink(arm, hardware, config.port, baud=config.baud,
                       end_state=config.end_state, rate_hz=config.rate_hz,
                       max_outage_s=config.max_outage_s)
    return Studio(session, link)


def start(config: StudioConfig, verbose: bool = False) -> StudioServer:
    """A studio serving ``config`` in a background thread (``stop()`` ends it).

    Args:
        config: the clip, the arm, the port and the HTTP port.
        verbose: log each request on standard error.

    Returns:
        The running :class:`StudioServer`; its ``url`` has the token.
    """
    return StudioServer(build(config), config.http_port, verbose).start()


def serve(config: StudioConfig, on_ready=None, verbose: bool = False) -> None:
    """Serve the studio until interrupted (Ctrl-C): the page at the URL with its token.

    Args:
        config: the clip, the arm, the port, the HTTP port, whether to open a browser.
        on_ready: called with the URL once the server listens (default: print it).
        verbose: log each request on standard error.
    """
    server = StudioServer(build(config), config.http_port, verbose)
    try:
        (on_ready or (lambda url: print(url, flush=True)))(server.url)
        arm = server.studio.session.arm
        for line in arm.warnings:
            print(f"warning: {arm.name}: {line}", file=sys.stderr)
        if config.open_browser:
            webbrowser.open(server.url)
        # What is built by now (the modules, the arm's model, the session) lives as long as
        # the server: out of the collector's sight, so that a full collection does not stall
        # live mode's cycle (seen: 0.45 s on a busy machine; the servos' bus watchdog stops
        # them after 0.1 s without a goal)
        gc.freeze()
        server.serve_forever()
    finally:
        server.close_sockets()
        server.studio.close()
        server.server_close()

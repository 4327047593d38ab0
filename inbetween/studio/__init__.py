"""``inbetween studio``: animate in the browser, served by a small local server.

:func:`serve` runs the studio until interrupted: one :class:`Session` (the clip, its arm,
undo and redo, the file on disk) behind a JSON API and a WebSocket (live mode, play on the
arm) on 127.0.0.1, guarded by a session token and Host/Origin checks, and the page (plain ES
modules in ``static/``). :func:`start` runs
one in a background thread (tests, notebooks); :class:`StudioConfig` says what to open.

Modules behind this facade: ``_session`` (the editing session and the plan the page draws),
``_clipdoc`` (the clip file as a format-preserving TOML document), ``_files`` (where a save
may write and how, which sound file is served), ``_api`` (one handler per endpoint),
``_server`` (the HTTP server, its checks and its limits), ``_live`` (the arm: live pose, play,
capture), ``_ws`` (the WebSocket's messages, over wsproto).
"""

from ._server import ServerLimits, StudioServer, serve, start
from ._session import Session, StudioConfig, StudioError

__all__ = ["ServerLimits", "Session", "StudioConfig", "StudioError", "StudioServer", "serve",
           "start"]

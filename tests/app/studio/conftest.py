"""Fixtures of the studio's browser tests: the real ``inbetween studio`` command on a copy of a
clip, and Debian's Chromium driven by Playwright for Python.

The browser tests need Chromium (``apt-get install -y chromium``) and Playwright (the test
extra: ``pip install -e '.[test]'``); Playwright runs the system's Chromium through
``executable_path`` and never downloads a browser. Where either is missing the tests skip
with that instruction, unless ``INBETWEEN_REQUIRE_BROWSER=1`` (set by ``.ci/run``), where
they fail. Screenshots of the main views are kept in ``$INBETWEEN_STUDIO_ARTIFACTS`` (default:
``<tmp>/inbetween-studio-artifacts``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import queue
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import urllib.error
import urllib.request
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
EXAMPLES = ROOT / "examples"
INSTALL = ("the studio's browser tests need Chromium and Playwright: apt-get install -y "
           "chromium, and pip install -e '.[test]'")
#: Headless Chromium's flags for WebGL on the CPU (SwiftShader), as on a machine without a GPU.
CHROMIUM_ARGS = ["--enable-unsafe-swiftshader", "--ignore-gpu-blocklist"]
START_TIMEOUT_S = 90.0


def find_chromium() -> str | None:
    """Debian's Chromium: ``$INBETWEEN_CHROMIUM``, else ``chromium`` or ``chromium-browser``
    on the PATH."""
    env = os.environ.get("INBETWEEN_CHROMIUM")
    if env and Path(env).is_file():
        return env
    return shutil.which("chromium") or shutil.which("chromium-browser")


def _unavailable(why: str) -> None:
    if os.environ.get("INBETWEEN_REQUIRE_BROWSER") == "1":
        pytest.fail(f"{why} (INBETWEEN_REQUIRE_BROWSER=1): {INSTALL}")
    pytest.skip(f"{why}: {INSTALL}")


@dataclass
class StudioServer:
    """A running ``inbetween studio``: its URL (with the token), the clip file it edits."""

    process: subprocess.Popen
    url: str
    clip: Path
    stdout: queue.Queue = field(default_factory=queue.Queue)

    @property
    def base(self) -> str:
        return self.url.split("/?", 1)[0]

    @property
    def token(self) -> str:
        return re.search(r"token=([^&]+)", self.url).group(1)

    def api(self, method: str, path: str, body: dict | None = None,
            headers: dict | None = None) -> tuple[int, dict]:
        """An API call from outside the page (the token sent unless ``headers`` replaces it)."""
        data = None if body is None else json.dumps(body).encode()
        h = {"X-Inbetween-Token": self.token, "Content-Type": "application/json"}
        h.update(headers or {})
        req = urllib.request.Request(self.base + path, data=data, method=method,
                                     headers={k: v for k, v in h.items() if v is not None})
        try:
            with urllib.request.urlopen(req, timeout=60) as r:
                return r.status, json.loads(r.read() or b"null")
        except urllib.error.HTTPError as e:
            return e.code, json.loads(e.read() or b"null")

    def state(self) -> dict:
        status, body = self.api("GET", "/api/state")
        assert status == 200, body
        return body


def start_studios(*specs: tuple[Path, str | None, tuple[str, ...]]) -> list[StudioServer]:
    """Several ``inbetween studio CLIP [--port PORT] OPTIONS…`` started together (their
    start-ups overlap), one ``(clip, port or None: no arm attached, options)`` each; the
    URL is each one's first line of standard output."""
    from studio_rig import default_sigint

    env = dict(os.environ, PYTHONFAULTHANDLER="1")   # studio_rig.interrupt's dump
    env.setdefault("MUJOCO_GL", "egl")
    launched = []
    for clip, port, extra in specs:
        ports = [] if port is None else ["--port", port]
        proc = subprocess.Popen(
            [sys.executable, "-m", "inbetween", "studio", str(clip), *ports, *extra],
            cwd=clip.parent, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint)
        lines: queue.Queue = queue.Queue()

        def pump(proc=proc, lines=lines) -> None:
            for line in proc.stdout:
                lines.put(line)
            lines.put(None)

        threading.Thread(target=pump, daemon=True).start()
        launched.append((clip, proc, lines))
    return [_first_line_url(*one) for one in launched]


def _first_line_url(clip: Path, proc: subprocess.Popen, lines: queue.Queue) -> StudioServer:
    try:
        first = lines.get(timeout=START_TIMEOUT_S)
    except queue.Empty:
        proc.kill()
        raise AssertionError(
            f"inbetween studio printed no URL within {START_TIMEOUT_S:g} s") from None
    if first is None:
        err = proc.stderr.read()
        raise AssertionError(f"inbetween studio ended before printing its URL: {err.strip()}")
    url = first.strip()
    assert re.fullmatch(r"http://127\.0\.0\.1:\d+/\?token=[\w-]+", url), url
    return StudioServer(proc, url, clip, lines)


def start_studio(clip: Path, *extra: str, port: str | None = "virtual") -> StudioServer:
    """``inbetween studio CLIP --port virtual`` (``port=None``: no arm attached)."""
    return start_studios((clip, port, extra))[0]


def stop_studio(server: StudioServer) -> None:
    server.process.terminate()
    try:
        server.process.wait(timeout=15)
    except subprocess.TimeoutExpired:
        server.process.kill()
        server.process.wait(timeout=5)


@dataclass
class _WaveStudio:
    """The run's one ``inbetween studio`` on a copy of examples/wave.toml (the virtual bus):
    started when first asked for, and reset to the file as it opened before every test."""

    folder: Path
    server: StudioServer | None = None
    opened: dict | None = None       # the clip as the server first read it

    @property
    def clip(self) -> Path:
        return self.folder / "wave.toml"

    def fresh(self) -> StudioServer:
        """The server, with the clip, its file, its history's effect and the arm as a new
        ``inbetween studio`` of the file has them (a new server where the last one ended).

        Through the API a person has: the arm stopped (``/api/stop``), the session's file
        moved back after a Save As (``/api/save`` to wave.toml), the file's text written
        again and read (``/api/reload``). The undo history is not emptied (the reload is an
        undoable edit): tests check that nothing was committed by the state's version."""
        s = self.server
        if s is None or s.process.poll() is not None:
            self._clean_folder()
            self.server = start_studio(self.clip)
            self.opened = self.server.state()["clip"]
            return self.server
        status, play = s.api("GET", "/api/play/status")
        assert status == 200, play
        if play["mode"] != "idle":
            assert s.api("POST", "/api/stop")[0] == 200
        if s.state()["file"] != str(self.clip):
            status, body = s.api("POST", "/api/save", {"path": str(self.clip),
                                                       "overwrite": True,
                                                       "confirm_outside": True})
            assert status == 200, body
        self._clean_folder()
        status, body = s.api("POST", "/api/reload")
        assert status == 200, body
        state = s.state()
        assert state["clip"] == self.opened, "the studio's reset did not bring back wave.toml"
        assert not state["dirty"] and not state["disk_changed"], state
        assert s.api("GET", "/api/play/status")[1]["mode"] == "idle"
        return s

    def _clean_folder(self) -> None:
        """Only wave.toml in the folder, with examples/wave.toml's text."""
        for path in self.folder.iterdir():
            if path.is_dir():
                shutil.rmtree(path)
            else:
                path.unlink()
        shutil.copyfile(EXAMPLES / "wave.toml", self.clip)


@pytest.fixture(scope="session")
def _wave_studio(tmp_path_factory) -> Iterator[_WaveStudio]:
    shared = _WaveStudio(tmp_path_factory.mktemp("wave-studio"))
    yield shared
    if shared.server is not None:
        stop_studio(shared.server)


@pytest.fixture
def studio(_wave_studio) -> StudioServer:
    """``inbetween studio`` on a copy of examples/wave.toml, with the virtual bus, as it
    opened the file: one server for the run (a start-up costs seconds), reset before each
    test. A test that needs a fresh server (its start-up, another clip or options) starts
    its own with ``studio_factory``."""
    return _wave_studio.fresh()


@pytest.fixture
def studio_factory():
    """``start(clip, *options)``: another ``inbetween studio`` (stopped after the test)."""
    servers: list[StudioServer] = []

    def start(clip: Path, *extra: str, port: str | None = "virtual") -> StudioServer:
        servers.append(start_studio(clip, *extra, port=port))
        return servers[-1]

    yield start
    for server in servers:
        stop_studio(server)


@pytest.fixture(scope="module")
def module_studios():
    """``start(*specs)``: studios started together (``start_studios``' specs), stopped
    after the test module."""
    servers: list[StudioServer] = []

    def start(*specs: tuple[Path, str | None, tuple[str, ...]]) -> list[StudioServer]:
        servers.extend(start_studios(*specs))
        return servers[-len(specs):]

    yield start
    for server in servers:
        stop_studio(server)


@pytest.fixture
def on_the_bus(tmp_path):
    """``(server, client)``: a studio in this process on a copy of wave.toml with the
    virtual bus, stopped after the test. Generous outage and watchdog allowances: this
    machine's two cores are shared, and a stream that a busy scheduler starves for 100 ms
    stops (as ``inbetween play`` would)."""
    from studio_rig import running, wave_copy

    with running(clip_path=wave_copy(tmp_path), port="virtual", max_outage_s=1.0) as (
            server, client):
        link = server.studio.link
        link.config = dataclasses.replace(link.config, watchdog_s=1.0)
        yield server, client


@pytest.fixture(scope="session")
def studio_artifacts() -> Path:
    """Where the tests keep their screenshots of the main views."""
    d = Path(os.environ.get("INBETWEEN_STUDIO_ARTIFACTS")
             or Path(tempfile.gettempdir()) / "inbetween-studio-artifacts")
    d.mkdir(parents=True, exist_ok=True)
    return d


@pytest.fixture(scope="session")
def studio_browser():
    """Headless Debian Chromium under Playwright (never a downloaded browser)."""
    chromium = find_chromium()
    if chromium is None:
        _unavailable("no Chromium found")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _unavailable("Playwright for Python is not installed")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, headless=True, args=CHROMIUM_ARGS)
        yield browser
        browser.close()


@pytest.fixture(scope="session")
def studio_context(studio_browser):
    """The run's one browser context: every test's page is a new page in it (a fresh
    document each; a context of its own would cost a renderer's start-up per test)."""
    context = studio_browser.new_context()
    yield context
    context.close()


def open_page(context, url: str, width: int = 1440, height: int = 900):
    """A new page of ``context`` on ``url``, ready (``body[data-ready]``); returns
    (page, errors: the page's script errors as they come)."""
    page = context.new_page()
    page.set_viewport_size({"width": width, "height": height})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.goto(url)
    page.wait_for_selector("body[data-ready='1']", timeout=60_000)
    return page, errors


def close_page(page, errors: list[str]) -> None:
    """Close a page of the shared context, its origin's storage (the markers) emptied first
    so that no later page of that origin finds it; fail on the page's own script errors
    (refused requests a test makes on purpose are not script errors)."""
    if not page.is_closed():
        with contextlib.suppress(Exception):   # a page the test left elsewhere
            page.evaluate("() => localStorage.clear()")
        page.close()
    script_errors = [e for e in errors if "Failed to load resource" not in e]
    assert not script_errors, f"the page's scripts failed: {script_errors}"


@pytest.fixture
def page_factory(studio_context):
    """``open(url)``: another page, ready; its scripts' errors fail the test."""
    opened = []

    def open_(url: str):
        page, errors = open_page(studio_context, url)
        opened.append((page, errors))
        return page

    yield open_
    for page, errors in opened:
        close_page(page, errors)


@pytest.fixture
def studio_page(studio_context, studio):
    """The studio's page on the ``studio`` server, loaded. The test fails if the page's own
    scripts raised (refused requests the test makes on purpose are not script errors)."""
    page, errors = open_page(studio_context, studio.url)
    page.studio_errors = errors
    yield page
    close_page(page, errors)

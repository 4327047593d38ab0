"""The studio's server guards the user's files and the machine, tried as an attacker on
127.0.0.1 would: saves outside the clip's folder and over files without a confirmation,
links planted at a save's temporary names and at its target, a linked sound file pointing
outside, a key far in the future, a body too large, slow clients, malformed JSON, and clients
that go away mid-request. Each case checks what is answered (one line) and that nothing
outside was written; none measures time."""

from __future__ import annotations

import json
import os
import resource
import socket
import stat
import wave
from pathlib import Path

import numpy as np
import pytest
from studio_rig import WAVE, Client, interrupt, running, wait_for

from inbetween.studio import ServerLimits, Session, StudioConfig, StudioError
from inbetween.studio._json import MAX_JSON_DEPTH
from inbetween.studio._session import MAX_PLAN_VALUES


@pytest.fixture
def folders(tmp_path) -> tuple[Path, Path]:
    """``(clip folder, a folder outside it)``, the clip ``wave.toml`` in the first."""
    inside, outside = tmp_path / "clip", tmp_path / "outside"
    inside.mkdir()
    outside.mkdir()
    (inside / "wave.toml").write_text(WAVE.read_text())
    return inside, outside


@pytest.fixture
def guarded(folders):
    inside, outside = folders
    with running(clip_path=inside / "wave.toml") as (server, client):
        yield server, client, inside, outside


def _listing(*folders: Path) -> dict[str, bytes | str]:
    """Every entry of ``folders`` (recursively): a file's bytes, a link's target."""
    out: dict[str, bytes | str] = {}
    for folder in folders:
        for p in sorted(folder.rglob("*")):
            if p.is_symlink():
                out[str(p)] = "-> " + os.readlink(p)
            elif p.is_file():
                out[str(p)] = p.read_bytes()
    return out


def _one_line(body: object) -> str:
    assert isinstance(body, dict) and isinstance(body["error"], str), body
    assert "\n" not in body["error"] and "Traceback" not in body["error"], body
    return body["error"]


def _wav(path: Path, seconds: float = 0.5, rate: int = 4000) -> None:
    samples = (0.5 * np.sin(np.arange(int(rate * seconds))) * 32767).astype("<i2")
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(rate)
        w.writeframes(samples.tobytes())


# -- saves ---------------------------------------------------------------------------------


def test_a_save_outside_the_clips_folder_needs_a_confirmed_absolute_path(guarded):
    server, c, inside, outside = guarded
    (inside / "sub").mkdir()
    before = _listing(outside)
    home_probe = Path("~/inbetween-guard-probe-never-written.toml")
    for path in ("../outside/x.toml", "sub/../../outside/x.toml", str(outside / "x.toml"),
                 str(home_probe), "/tmp/../" + str(outside / "x.toml").lstrip("/")):
        status, body = c.post("/api/save", {"path": path})
        line = _one_line(body)
        assert status in (400, 409) and "outside the clip's folder" in line or \
            "stays inside the clip's folder" in line, (path, body)
        if status == 409:   # an absolute path: the page may ask, and send it again
            assert body["confirm"] == "confirm_outside" and Path(body["path"]).is_absolute()
    assert _listing(outside) == before and not home_probe.expanduser().exists()
    # a relative path cannot be confirmed out of the folder
    status, body = c.post("/api/save", {"path": "../outside/x.toml", "confirm_outside": True})
    assert status == 400 and "stays inside" in _one_line(body)
    assert not (outside / "x.toml").exists()
    # the user typed the absolute path and confirmed it
    status, saved = c.post("/api/save", {"path": str(outside / "x.toml"),
                                         "confirm_outside": True})
    assert status == 200 and saved["file"] == str((outside / "x.toml").resolve())
    assert (outside / "x.toml").read_text() == (inside / "wave.toml").read_text()


def test_an_existing_file_is_replaced_only_when_confirmed_and_only_a_clip(guarded):
    server, c, inside, outside = guarded
    (inside / "copy.toml").write_text(WAVE.read_text().replace("duration_s = 6.0",
                                                               "duration_s = 7.0"))
    (inside / "notes.toml").write_text('title = "my notes"\n[todo]\nitems = ["a", "b"]\n')
    (outside / "notes.toml").write_text('title = "elsewhere"\n')
    (inside / "broken.toml").write_text("arm = \n")
    before = _listing(inside, outside)
    status, body = c.post("/api/save", {"path": "copy.toml"})
    assert status == 409 and body["confirm"] == "overwrite" and "exists" in _one_line(body)
    assert body["path"] == str((inside / "copy.toml").resolve())
    for request in ({"path": "notes.toml", "overwrite": True},
                    {"path": "broken.toml", "overwrite": True},
                    {"path": str(outside / "notes.toml"), "overwrite": True,
                     "confirm_outside": True}):
        status, body = c.post("/api/save", request)
        assert status == 409 and "is not a clip file" in _one_line(body), body
        assert "confirm" not in body      # no confirmation would change it
    assert _listing(inside, outside) == before
    assert c.get("/api/state")[1]["file"] == str(inside / "wave.toml")   # still its own file
    (inside / "copy.toml").chmod(0o640)
    status, saved = c.post("/api/save", {"path": "copy.toml", "overwrite": True})
    assert status == 200 and (inside / "copy.toml").read_text() == WAVE.read_text()
    assert stat.S_IMODE((inside / "copy.toml").stat().st_mode) == 0o640   # kept
    status, _ = c.post("/api/save", {})          # its own file now: no question
    assert status == 200


def test_a_save_never_writes_through_a_link(guarded):
    """Links planted at the old predictable temporary names and at the target: nothing
    outside is written, the links stay links, no temporary file is left behind."""
    server, c, inside, outside = guarded
    victim = outside / "victim.txt"
    victim.write_text("precious\n")
    clip_victim = outside / "victim.toml"       # a clip, so only the link refuses it
    clip_victim.write_text(WAVE.read_text())
    for name in ("wave.toml", "copy.toml", "linked.toml"):
        for pid in {os.getpid(), os.getppid(), 1, *range(os.getpid() - 3, os.getpid() + 4)}:
            (inside / f".{name}.{pid}.tmp").symlink_to(victim)
    (inside / "linked.toml").symlink_to(clip_victim)
    before_outside = _listing(outside)
    before_links = {p.name for p in inside.iterdir() if p.is_symlink()}
    _, state = c.get("/api/state")
    clip = json.loads(json.dumps(state["clip"]))
    clip["tracks"]["elbow_pitch"]["keys"][1]["deg"] = 21
    assert c.post("/api/clip", {"clip": clip})[0] == 200
    assert c.post("/api/save", {})[0] == 200                               # its own file
    assert c.post("/api/save", {"path": "copy.toml"})[0] == 200            # a new one
    for request in ({"path": "linked.toml"}, {"path": "linked.toml", "overwrite": True},
                    {"path": str(inside / "linked.toml"), "overwrite": True,
                     "confirm_outside": True}):
        status, body = c.post("/api/save", request)
        assert status == 409 and "symbolic link" in _one_line(body), body
    assert _listing(outside) == before_outside
    assert {p.name for p in inside.iterdir() if p.is_symlink()} == before_links
    regular = sorted(p.name for p in inside.iterdir() if not p.is_symlink())
    assert regular == ["copy.toml", "wave.toml"]           # no temporary file left
    assert "deg = 21" in (inside / "wave.toml").read_text()


def test_a_clip_file_that_is_a_link_is_not_saved_through_it(folders):
    inside, outside = folders
    real = outside / "real.toml"
    real.write_text(WAVE.read_text())
    (inside / "link.toml").symlink_to(real)
    s = Session(StudioConfig(clip_path=inside / "link.toml"))
    with pytest.raises(StudioError, match="symbolic link") as e:
        s.save()
    assert e.value.status == 409 and real.read_text() == WAVE.read_text()
    assert (inside / "link.toml").is_symlink()


# -- audio ---------------------------------------------------------------------------------


def test_audio_is_served_only_from_inside_the_clips_folder(guarded):
    server, c, inside, outside = guarded
    _wav(outside / "secret.wav")
    _wav(inside / "own.wav")
    (inside / "show.wav").symlink_to(outside / "secret.wav")      # a link pointing outside
    (inside / "passwd.wav").symlink_to("/etc/passwd")
    (inside / "alias.wav").symlink_to(inside / "own.wav")          # a link that stays inside
    os.mkfifo(inside / "pipe.wav")
    _, state = c.get("/api/state")

    def audio(name: str) -> tuple[int, object, int, object]:
        assert c.post("/api/clip", {"clip": dict(state["clip"], audio=name)})[0] == 200
        status, body = c.get("/api/audio")
        p_status, peaks = c.get("/api/audio/peaks?bins=10")
        return status, body, p_status, peaks

    for name in ("show.wav", "passwd.wav", "../outside/secret.wav", str(outside / "secret.wav")):
        status, body, p_status, peaks = audio(name)
        assert status == 403 and "outside the clip's folder" in _one_line(body), (name, body)
        assert p_status == 403 and "outside" in _one_line(peaks)
    status, body, _, _ = audio("pipe.wav")
    assert status == 404 and "not a regular file" in _one_line(body)
    for name in ("own.wav", "alias.wav"):
        status, data, p_status, peaks = audio(name)
        assert status == 200 and data == (inside / "own.wav").read_bytes()
        assert p_status == 200 and len(peaks["peaks"]) == 10


# -- the plan's budget ---------------------------------------------------------------------


def test_a_key_far_in_the_future_is_refused_before_anything_is_sampled(guarded):
    server, c, inside, outside = guarded
    _, state = c.get("/api/state")
    clip = json.loads(json.dumps(state["clip"]))
    clip.pop("duration_s")
    clip["tracks"]["base_yaw"]["keys"].append({"t": 30000.0, "deg": 0})
    rss_before_kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    for path in ("/api/clip", "/api/preview"):
        status, body = c.post(path, {"clip": clip})
        line = _one_line(body)
        assert status == 409 and "30000 s" in line and f"{MAX_PLAN_VALUES:,}" in line, line
    grown_mib = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss_before_kib) / 1024
    assert grown_mib < 256, f"the refusal grew the process by {grown_mib:.0f} MiB"
    after = c.get("/api/state")[1]
    assert after["version"] == state["version"] and after["clip"] == state["clip"]
    # an hour at 100 fps still opens; the page gets a decimated plan and body poses
    clip["tracks"]["base_yaw"]["keys"][-1]["t"] = 3600.0
    status, long = c.post("/api/clip", {"clip": clip, "body_poses": False})
    assert status == 200 and long["plan"]["duration_s"] == 3600.0
    assert len(long["plan"]["t_s"]) <= 2000
    status, _, headers = c.request("GET", "/api/plan/body_poses")
    assert status == 200 and int(headers["X-Inbetween-Shape"].split(",")[0]) <= 2000
    status, body = c.post("/api/retime", {"mode": "local"})
    assert status == 409 and "up to 600 s" in _one_line(body)


def test_a_clip_file_over_the_budget_does_not_open(folders):
    inside, _ = folders
    long = inside / "long.toml"
    long.write_text(WAVE.read_text().replace("duration_s = 6.0", "duration_s = 30000.0"))
    with pytest.raises(StudioError, match=r"30000 s at .* over the studio's limit"):
        Session(StudioConfig(clip_path=long))


# -- the HTTP level ------------------------------------------------------------------------


def _connect(server, timeout_s: float = 30.0) -> socket.socket:
    return socket.create_connection(("127.0.0.1", server.server_port), timeout=timeout_s)


def _answer(sock: socket.socket) -> tuple[int, dict, bytes]:
    """The status, the JSON body and the rest read from ``sock`` until the server closes."""
    data = b""
    while chunk := sock.recv(65536):
        data += chunk
    head, _, body = data.partition(b"\r\n\r\n")
    return int(head.split()[1]), json.loads(body), data


def _head(server, method: str, path: str, token: str | None, extra: str) -> bytes:
    lines = [f"{method} {path} HTTP/1.1", f"Host: 127.0.0.1:{server.server_port}"]
    if token is not None:
        lines.append(f"X-Inbetween-Token: {token}")
    return ("\r\n".join(lines) + "\r\n" + extra + "\r\n").encode()


def test_a_body_over_the_limit_is_refused_by_its_length_without_being_read(guarded):
    """Only the headers are sent: an answer at all proves the body was not waited for."""
    server, c, inside, outside = guarded
    fifty_mb = 50 * 1024 * 1024
    for token in (server.token, None, "wrong"):
        with _connect(server) as s:
            s.sendall(_head(server, "POST", "/api/clip", token,
                            f"Content-Type: application/json\r\nContent-Length: {fifty_mb}\r\n"))
            status, body, raw = _answer(s)
        assert status == 413 and str(fifty_mb) in _one_line(body), body
        assert b"Connection: close" in raw
    # a refused token: 403 at once, the (small) body never waited for
    with _connect(server) as s:
        s.sendall(_head(server, "POST", "/api/clip", "wrong", "Content-Length: 1000\r\n"))
        status, body, _ = _answer(s)
    assert status == 403 and "session token" in _one_line(body)
    for extra, want in (("", 411), ("Content-Length: -1\r\n", 400),
                        ("Content-Length: +5\r\n", 400), ("Content-Length: 5, 6\r\n", 400),
                        ("Content-Length: 2\r\nContent-Length: 3\r\n", 400),
                        ("Content-Length: 99999999999999999999999\r\n", 400)):
        with _connect(server) as s:
            s.sendall(_head(server, "POST", "/api/undo", server.token, extra))
            status, body, _ = _answer(s)
        assert status == want and "Content-Length" in _one_line(body), (extra, body)
    assert c.get("/api/state")[1]["version"] == 0


def test_a_slow_client_is_cut_off_and_the_others_are_answered():
    limits = ServerLimits(timeout_s=0.5, request_timeout_s=1.5)
    with running(limits=limits, clip_path=WAVE) as (server, c):
        stalled = _connect(server)               # half a request line, then nothing
        stalled.sendall(b"POST /api/clip HTT")
        late_body = _connect(server)             # the head, then a part of the body
        late_body.sendall(_head(server, "POST", "/api/clip", server.token,
                                "Content-Length: 100\r\n") + b'{"clip":')
        assert c.get("/api/state")[0] == 200     # the others are answered meanwhile
        assert stalled.recv(65536) == b""        # closed by the server, without an answer
        status, body, _ = _answer(late_body)
        assert status == 408 and "timed out" in _one_line(body)
        stalled.close()
        late_body.close()
        # a client that trickles a byte within every read's timeout is cut off all the same
        trickle = _connect(server)
        trickle.sendall(b"GET /api/state HTTP/1.1\r\nX-Long: ")
        cut_off = False
        for _ in range(200):
            try:
                trickle.sendall(b"x")
                trickle.settimeout(0.2)
                cut_off = trickle.recv(1) == b""
            except TimeoutError:
                continue
            except OSError:          # reset by the server
                cut_off = True
            if cut_off:
                break
        trickle.close()
        assert cut_off
        assert c.get("/api/state")[0] == 200


_DEEP = b'{"clip": ' + b"[" * (MAX_JSON_DEPTH + 5) + b"]" * (MAX_JSON_DEPTH + 5) + b"}"


@pytest.mark.parametrize("path,raw,why", [
    ("/api/clip", b'{"clip": {', "not JSON"),
    ("/api/clip", b'{"clip": {"fps": ' + b"9" * 5000 + b"}}", "too large a whole number"),
    ("/api/capture", b'{"t_s": ' + str(2 ** 64).encode() + b"}", "too large a whole number"),
    ("/api/clip", b'{"clip": {"fps": 1e400}}', "out of the range"),
    ("/api/clip", b'{"clip": ' + b"[" * 100_000 + b"}", "nested deeper"),
    ("/api/clip", _DEEP, "nested deeper"),
    ("/api/save", b'{"path": "a\\u0000b.toml"}', "NUL"),
    ("/api/save", b'{"path": "copy.toml", "overwrite": "yes"}', "expected true or false"),
    ("/api/save", b'{"path": ["x.toml"]}', "expected a string or null"),
    ("/api/clip", b'{"clip": {"arm": "desk6", "audio": "x\\u0000.wav"}}', "NUL"),
    ("/api/retime", b'{"mode": {"a": 1}}', "expected a string"),
])
def test_a_malformed_request_is_400_with_one_line_and_writes_nothing(guarded, path, raw, why):
    server, c, inside, outside = guarded
    before = _listing(inside, outside)
    version = c.get("/api/state")[1]["version"]
    status, body, _ = c.request("POST", path, raw=raw)
    assert status == 400 and why in _one_line(body), body
    assert _listing(inside, outside) == before
    assert c.get("/api/state")[1]["version"] == version


def test_a_websocket_message_is_read_as_strictly(guarded):
    from studio_rig import WebSocketClient

    server, c, inside, outside = guarded
    ws = WebSocketClient(server)
    try:
        for text, why in (('{"type": "status", "id": ' + "9" * 400 + "}", "too large"),
                          ('{"type": "stat\\u0000us"}', "NUL"),
                          ("[" * 10_000, "nested deeper")):
            ws.send(text)
            answer = ws.recv()
            assert answer["type"] == "error" and why in answer["error"], answer
    finally:
        ws.close()


def test_no_traceback_for_clients_that_go_away(folders, studio_factory):
    """The command as a user runs it; clients that hang up at every stage of a request."""
    inside, _ = folders
    server = studio_factory(inside / "wave.toml", port=None)
    port, token = int(server.base.rsplit(":", 1)[1]), server.token
    host = f"Host: 127.0.0.1:{port}\r\n"

    def hang_up(data: bytes, reset: bool, read: bool = False) -> None:
        s = socket.create_connection(("127.0.0.1", port), timeout=30)
        if data:
            s.sendall(data)
        if read:
            s.recv(16)
        if reset:       # an RST instead of a FIN: ConnectionResetError on the server's side
            s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, b"\x01\x00\x00\x00\x00\x00\x00\x00")
        s.close()

    for reset in (False, True):
        hang_up(b"", reset)
        hang_up(b"GET /api/sta", reset)
        hang_up(f"POST /api/clip HTTP/1.1\r\n{host}Content-Length: 500\r\n\r\n{{".encode(), reset)
        hang_up(f"POST /api/clip HTTP/1.1\r\n{host}X-Inbetween-Token: {token}\r\n"
                f"Content-Length: 500\r\n\r\n{{\"clip\"".encode(), reset)
        hang_up(f"GET /api/state HTTP/1.1\r\n{host}X-Inbetween-Token: {token}\r\n\r\n".encode(),
                reset, read=True)
        hang_up(f"GET /api/plan/body_poses HTTP/1.1\r\n{host}X-Inbetween-Token: {token}\r\n"
                f"\r\n".encode(), reset)
    assert wait_for(lambda: server.api("GET", "/api/state")[0] == 200)
    err = interrupt(server.process)
    assert server.process.returncode == 0, err
    assert "Traceback" not in err and "Error" not in err, err


def test_a_foreign_client_without_the_token_costs_no_body_read(guarded):
    """Host refused before the body: the answer comes though the body never does."""
    server, c, inside, outside = guarded
    with _connect(server) as s:
        s.sendall(b"POST /api/clip HTTP/1.1\r\nHost: evil.example\r\nContent-Length: 1000\r\n\r\n")
        status, body, _ = _answer(s)
    assert status == 403 and "Host" in _one_line(body)
    assert Client(server).get("/api/state")[0] == 200

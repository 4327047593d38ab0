"""The studio's page with the lean edit answer, the drag preview, the cached canvas layers and
the WebSocket, in headless Chromium against the real ``inbetween studio`` server: an edit's
answer goes without body poses and the 3D view still gets the re-planned ones; a key dragged
in the graph has its curve re-planned under the mouse before the release; playback repaints
only the playheads' strips, and the picture is the one a full redraw makes; live mode and play
on the arm go over the WebSocket (the servos read back over the bus), and a WebSocket without
the token or from another origin is refused."""

from __future__ import annotations

import numpy as np
import pytest
from test_page import (
    drag,
    edits_done,
    foreign_page,
    key_state,
    pixels,
    servos_reach_the_scrubbed_pose,
    timeline_x,
    wait_edit,
)

WS_STATE_JS = """(url) => new Promise((resolve) => {
  const ws = new WebSocket(url);
  ws.onopen = () => { ws.close(); resolve('open'); };
  ws.onclose = (e) => resolve('refused ' + e.code);
})"""


def _api_requests(page) -> list[str]:
    urls: list[str] = []
    page.on("request", lambda r: urls.append(r.url) if "/api/" in r.url else None)
    return urls


def test_an_edit_answers_without_body_poses_and_the_3d_view_gets_the_new_ones(studio_page,
                                                                               studio):
    page = studio_page
    p = page.evaluate("() => studio.graph.keyScreen('track:shoulder_pitch', 1)")
    before = edits_done(page)
    with page.expect_response(lambda r: r.url.endswith("/api/clip")) as response:
        drag(page, p["x"], p["y"], p["x"], p["y"] - 50)
    answer = response.value.json()
    wait_edit(page, before)
    assert "body_poses" not in answer["plan"]                      # the lean answer
    assert answer["plan"]["q_deg"] and answer["version"] >= 1
    version = answer["version"]
    page.wait_for_function(f"() => document.body.dataset.posesVersion === '{version}'")
    # the view poses the arm from the re-planned body poses (the server's full state's)
    state = studio.state()
    assert state["version"] == version
    want = np.array(state["plan"]["body_poses"])
    got = np.array(page.evaluate("() => Array.from(studio.view._plan.poses)")).reshape(want.shape)
    np.testing.assert_allclose(got, want, atol=1e-6)
    assert page.evaluate("() => studio.view._plan.poseT === studio.view._plan.t")
    assert page.evaluate("() => studio.metrics.poses") >= 1


def test_the_curve_follows_the_mouse_while_a_key_is_dragged(studio_page, studio):
    page = studio_page
    version = studio.state()["version"]
    k = key_state(studio, "base_yaw", 1)                      # t = 1.5 s, 20°
    p = page.evaluate("() => studio.graph.keyScreen('track:base_yaw', 1)")
    page.mouse.move(p["x"], p["y"])
    page.mouse.down()
    page.mouse.move(p["x"], p["y"] - 60, steps=6)
    # the previews caught up with the mouse (one request at a time, the latest clip last)
    page.wait_for_function("() => studio.previewPlan && studio.metrics.previews >= 1"
                           " && !studio.previewBusy && !studio.previewWanted")
    dv = page.evaluate("() => studio.graph.drag.dv")
    assert dv > 10
    # the drawn curve is the planner's plan of the dragged key, before any edit is made
    at_key = page.evaluate(f"""() => {{ const p = studio.previewPlan;
        const i = p.t_s.findIndex(t => t >= {k['t']} - 1e-9); return p.q_deg[i][0]; }}""")
    assert abs(at_key - (k["deg"] + dv)) < 1.5, (at_key, k["deg"], dv)
    assert key_state(studio, "base_yaw", 1) == k and studio.state()["version"] == version
    before = edits_done(page)
    page.mouse.up()
    wait_edit(page, before)
    moved = key_state(studio, "base_yaw", 1)
    assert moved["deg"] > k["deg"] + 10
    assert page.evaluate("() => studio.previewPlan") is None


def test_playback_moves_the_playheads_and_repaints_no_canvas(studio_page):
    """On the page's clock, faked (Playwright's ``page.clock``): the animation frames come
    when the test advances it, so what playback does per frame is counted against the
    frames drawn, on a machine of any speed."""
    page = studio_page
    views = "[studio.graph, studio.dope, studio.timeline]"
    checksum = f"""() => {views}.map(v => {{
        const d = v.ctx.getImageData(0, 0, v.canvas.width, v.canvas.height).data;
        let h = 0; for (let i = 0; i < d.length; i += 7) h = (h * 31 + d[i]) >>> 0; return h; }})"""
    page.clock.install()
    page.clock.pause_at(page.evaluate("() => Date.now()") + 1000)
    # the test's own count of animation frames (one callback a frame, as the page's own)
    page.evaluate("""() => { window.framesSeen = 0;
        const count = () => { window.framesSeen += 1; requestAnimationFrame(count); };
        requestAnimationFrame(count); }""")
    page.evaluate("() => studio.setTime(0.3)")
    page.clock.run_for(100)
    before = page.evaluate(f"() => {views}.map(v => ({{...v.paints}}))")
    pictures = page.evaluate(checksum)
    frames0 = page.evaluate("() => window.framesSeen")
    page.evaluate("() => studio.play()")
    page.clock.run_for(600)
    page.evaluate("() => studio.pause()")
    frames = page.evaluate("() => window.framesSeen") - frames0
    page.clock.run_for(100)
    after = page.evaluate(f"() => {views}.map(v => ({{...v.paints}}))")
    assert frames >= 30                                          # 600 ms of 16 ms frames
    assert page.evaluate("() => studio.time") == pytest.approx(0.9, abs=0.02)   # 0.6 s played
    for b, a in zip(before, after, strict=True):
        assert a["playhead"] - b["playhead"] >= frames - 1, (b, a, frames)   # every frame
        assert a["full"] == b["full"], (b, a)                    # no canvas redrawn
    assert page.evaluate(checksum) == pictures
    page.clock.resume()
    # each playhead's layer stands over its view at the time's x (CSS px of the canvas)
    where = page.evaluate(f"""() => {views}.map(v => {{
        const c = v.canvas.getBoundingClientRect(), h = v.head.getBoundingClientRect();
        return [h.left + h.width / 2 - c.left, v.X(studio.time), h.top - c.top]; }})""")
    for x_head, x_time, top in where:
        assert abs(x_head - x_time) <= 1.0 and -1.5 <= top <= 1.5, where
    # and it is on screen: the playhead's blue in the graph's column at that time
    img = pixels(page.locator("#graph").screenshot())
    x = round(where[0][1])
    column = img[40:-40, max(0, x - 2):x + 3]
    blue = (column[..., 2] - column[..., 0] > 100) & (column[..., 2] > 180)   # #4aa3ff's blue
    assert blue.any(axis=1).mean() > 0.9


def test_live_mode_goes_over_the_websocket_and_moves_the_virtual_servos(studio_page, studio):
    page = studio_page
    urls = _api_requests(page)
    assert page.evaluate("() => document.body.dataset.socket") == "open"
    page.check("#chk-live")
    page.wait_for_selector("body[data-live='1'][data-live-via='websocket']")
    x0, y = timeline_x(page, 0.0)
    x1, _ = timeline_x(page, 2.4)
    drag(page, x0, y, x1, y, steps=12)
    page.wait_for_function("() => (studio.metrics.live || []).length >= 3 && !studio.panels.liveBusy")
    live = page.evaluate("() => studio.metrics.live")
    assert all(m["via"] == "websocket" and m["sent_ms"] >= 0 for m in live), live
    assert "WebSocket" in page.locator("#arm-status").inner_text()
    assert not [u for u in urls if "/api/live" in u], urls        # no HTTP for live mode
    servos_reach_the_scrubbed_pose(page, studio)
    page.uncheck("#chk-live")
    page.wait_for_selector("body[data-live='0']")
    status, body = studio.api("GET", "/api/play/status")
    assert status == 200 and body["mode"] == "idle"


def test_play_on_arm_streams_its_status_over_the_websocket(studio_page, studio):
    page = studio_page
    urls = _api_requests(page)
    page.click("#btn-play-arm")
    page.wait_for_function("() => document.body.dataset.armRunning === '1'", timeout=30_000)
    page.wait_for_function("() => document.getElementById('arm-progress').value > 0.05",
                           timeout=30_000)
    page.click("#btn-stop-arm")
    page.wait_for_function("() => document.body.dataset.armRunning === '0'", timeout=30_000)
    assert not [u for u in urls if "/api/play" in u or "/api/stop" in u], urls   # no polling
    status, body = studio.api("GET", "/api/play/status")
    assert status == 200 and body["running"] is False


def test_a_websocket_without_the_token_or_from_another_origin_is_refused(studio_page, studio,
                                                                         tmp_path):
    page = studio_page
    ws = studio.base.replace("http://", "ws://") + "/api/ws"
    # from the studio's own origin (another tab of it: the refusals are logged as console
    # errors, which the studio page's fixture would take for its own scripts' failures)
    own = page.context.new_page()
    own.goto(studio.base + "/static/studio.css")
    assert own.evaluate(WS_STATE_JS, f"{ws}?token={studio.token}") == "open"
    for url in (ws, f"{ws}?token=", f"{ws}?token=not-the-token"):
        assert own.evaluate(WS_STATE_JS, url).startswith("refused"), url
    own.close()
    # another origin (a page served from another port) is refused even with the token
    with foreign_page(page, tmp_path) as (foreign, _):
        assert foreign.evaluate(WS_STATE_JS, f"{ws}?token={studio.token}").startswith("refused")
    # the page's own socket is still open and the studio still answers
    assert page.evaluate("() => studio.socket.isOpen")
    assert studio.api("GET", "/api/state")[0] == 200

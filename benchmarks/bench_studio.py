"""The studio: an edit in the page → the re-planned curves drawn, timed in the browser.

``inbetween studio`` runs on a 10 s, 6-joint clip at 100 fps (desk6, a key a second on every
joint: 1,001 samples) and headless Chromium (Debian's package, driven by Playwright) opens the
page. Each of 100 edits moves one key by ±0.5° through the page's own edit path (a new clip
POSTed to /api/clip, the server plans it with the planner the CLI uses and checks the limits,
the page takes the new state and redraws the graph editor, the dope sheet, the timeline and
the 3D view's plan); ``performance.now()`` in the page measures from the edit to the end of
the redraw, split into the server's answer (HTTP, JSON, planning, limits, FK of every body)
and the page's redraw; "painted" adds the wait for the next animation frame. Goal (issue 14):
the median ≤ 50 ms. The edit's answer is the lean one (the plan without the 3D view's body
poses, which the page fetches apart, as float32, once the curves are drawn); the rows also
give the wait until those poses are in the 3D view.

Then live mode: ``inbetween studio --port virtual`` (the virtual servo bus), live mode on, and
100 scrubs of the playhead, each to another time and waited for: the page sends the pose under
the playhead over the WebSocket and the server acknowledges it once live mode's cycle has
written the goal towards it to the servos. "scrub → acknowledged" is the page's clock from the
scrub to the acknowledgement (an upper bound of scrub → pose at the servos); "server: sent"
is the server's from the message's arrival to the goal written (live mode runs at 100 Hz, so
up to a period). The same over HTTP (the page's fallback) for comparison. Goal (issue 14): the
pose at the servos ≤ 30 ms after the scrub, median.

``--quick``: 20 edits, 20 scrubs. Skipped (no rows) where no Chromium is found.
Run: ``MUJOCO_GL=egl python benchmarks/bench_studio.py [--quick]``.
"""

from __future__ import annotations

import os
import queue
import re
import shutil
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

import numpy as np

GOAL_MS = 50.0
LIVE_GOAL_MS = 30.0
DURATION_S = 10
JOINTS = ("base_yaw", "shoulder_pitch", "elbow_pitch", "wrist_roll", "wrist_pitch", "tool_roll")
AMPLITUDE_DEG = (40, 25, 30, 60, 35, 80)
HOME_DEG = (0, 20, 70, 0, 60, 0)

EDITS_JS = """
async (n) => {
  const start = studio.metrics.count('edits');
  const painted = [];
  const posed = [];
  for (let i = 0; i < n; i++) {
    const t0 = performance.now();
    const dv = i % 2 ? -0.5 : 0.5;
    const ok = await studio.edit((c) => { c.tracks.shoulder_pitch.keys[5].deg += dv; }, 'bench');
    const why = () => document.getElementById('message-text').textContent;
    if (!ok) throw new Error('edit refused: ' + why());
    await new Promise((r) => requestAnimationFrame(() => r()));
    painted.push(performance.now() - t0);
    const v = studio.state.version;
    while (document.body.dataset.posesVersion !== String(v)) {
      await new Promise((r) => setTimeout(r, 1));
    }
    posed.push(performance.now() - t0);
  }
  return { edits: studio.metrics.since('edits', start), painted, posed };
}
"""

SCRUBS_JS = """
async (n) => {
  const live = () => studio.metrics.count('live');
  const dur = studio.duration();
  const start = live();
  for (let i = 0; i < n; i++) {
    const before = live();
    studio.setTime(((i * 0.37) % 1) * dur, { scrub: true });
    while (live() === before || studio.panels.liveBusy) await new Promise((r) => setTimeout(r, 1));
    await new Promise((r) => setTimeout(r, 15));   // a scrub's pace: the next mouse move
  }
  return studio.metrics.since('live', start);
}
"""


def find_chromium() -> str | None:
    env = os.environ.get("INBETWEEN_CHROMIUM")
    if env and Path(env).is_file():
        return env
    return shutil.which("chromium") or shutil.which("chromium-browser")


def clip_text() -> str:
    """A 10 s clip keying all six joints of desk6 once a second (a slow sway)."""
    out = ['arm = "desk6"', "fps = 100", f"duration_s = {DURATION_S}", ""]
    for j, name in enumerate(JOINTS):
        keys = []
        for s in range(DURATION_S + 1):
            deg = HOME_DEG[j] + AMPLITUDE_DEG[j] * np.sin(0.9 * s + j) * (0 < s < DURATION_S)
            keys.append(f"[{s}, {deg:.2f}]")
        out += [f"[tracks.{name}]", "keys = [" + ", ".join(keys) + "]", ""]
    return "\n".join(out)


def start_studio(clip: Path, *extra: str) -> tuple[subprocess.Popen, str]:
    env = dict(os.environ)
    env.setdefault("MUJOCO_GL", "egl")
    proc = subprocess.Popen([sys.executable, "-m", "inbetween", "studio", str(clip), *extra],
                            env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=lambda: lines.put(proc.stdout.readline()), daemon=True).start()
    try:
        url = lines.get(timeout=90).strip()
    except queue.Empty:
        proc.kill()
        raise RuntimeError("inbetween studio printed no URL within 90 s") from None
    if not re.match(r"http://127\.0\.0\.1:\d+/\?token=", url):
        proc.kill()
        raise RuntimeError(f"inbetween studio: unexpected first line {url!r}")
    return proc, url


def _stats(name: str, values: list[float]) -> dict:
    a = np.asarray(values)
    return {"case": name, "n": int(a.size), "median_ms": float(np.median(a)),
            "p90_ms": float(np.percentile(a, 90)), "min_ms": float(a.min()),
            "max_ms": float(a.max())}


def _live(browser, clip: Path, n: int) -> dict[str, list[dict]]:
    """Live mode's scrubs on the virtual bus, over the WebSocket and then over HTTP."""
    proc, url = start_studio(clip, "--port", "virtual")
    try:
        page = browser.new_page(viewport={"width": 1440, "height": 900})
        page.goto(url)
        page.wait_for_selector("body[data-ready='1']", timeout=60_000)
        out = {}
        for via in ("websocket", "http"):
            if via == "http":
                page.evaluate("() => studio.socket.close()")
                page.wait_for_function("() => !studio.socket.isOpen")
            page.check("#chk-live")
            page.wait_for_selector(f"body[data-live='1'][data-live-via='{via}']")
            page.evaluate(SCRUBS_JS, 5)                     # warm up
            out[via] = page.evaluate(SCRUBS_JS, n)
            page.uncheck("#chk-live")
            page.wait_for_selector("body[data-live='0']")
        page.close()
        return out
    finally:
        proc.terminate()
        proc.wait(timeout=15)


def main(quick: bool = False) -> list[dict]:
    chromium = find_chromium()
    if chromium is None:
        print("skipped: no Chromium (apt-get install -y chromium)")
        return []
    from playwright.sync_api import sync_playwright

    n = 20 if quick else 100
    with tempfile.TemporaryDirectory() as tmp:
        clip = Path(tmp) / "sway10s.toml"
        clip.write_text(clip_text())
        proc, url = start_studio(clip)
        try:
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=chromium, headless=True,
                                            args=["--enable-unsafe-swiftshader",
                                                  "--ignore-gpu-blocklist"])
                page = browser.new_page(viewport={"width": 1440, "height": 900})
                page.goto(url)
                page.wait_for_selector("body[data-ready='1']", timeout=60_000)
                samples = page.evaluate("() => studio.state.plan.t_s.length")
                page.evaluate(EDITS_JS, 5)                  # warm up: JIT, caches
                r = page.evaluate(EDITS_JS, n)
                page.close()
                proc.terminate()
                proc.wait(timeout=15)
                live = _live(browser, clip, n)
                browser.close()
        finally:
            if proc.poll() is None:
                proc.terminate()
                proc.wait(timeout=15)
    edits = r["edits"]
    rows = [
        _stats("edit → curves drawn", [e["ms"] for e in edits]),
        _stats("  of it: the server's answer", [e["answer_ms"] for e in edits]),
        _stats("  of it: the page's redraw", [e["draw_ms"] for e in edits]),
        _stats("edit → painted (next frame)", r["painted"]),
        _stats("edit → body poses in the 3D view", r["posed"]),
    ]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    for row in rows:
        row.update(samples=samples, joints=len(JOINTS), duration_s=DURATION_S, goal_ms=GOAL_MS,
                   load_1min=load)
    live_rows = []
    for via, label in (("websocket", "WebSocket"), ("http", "HTTP")):
        ms = live[via]
        live_rows += [
            _stats(f"live, {label}: scrub → acknowledged", [m["scrub_to_ack_ms"] for m in ms]),
            _stats(f"live, {label}: server: sent", [m["sent_ms"] for m in ms]),
        ]
    for row in live_rows:
        row.update(via=row["case"].split(",")[1].split(":")[0].strip(), goal_ms=LIVE_GOAL_MS,
                   load_1min=load)
    print(f"desk6, {DURATION_S} s, {len(JOINTS)} joints at 100 fps ({samples} samples), "
          f"{n} edits, headless Chromium; load average {load:.1f} (shared machine)")
    print(f"{'case':<40}{'median ms':>10}{'p90 ms':>9}{'min':>7}{'max':>7}")
    for row in rows + live_rows:
        print(f"{row['case']:<40}{row['median_ms']:>10.1f}{row['p90_ms']:>9.1f}"
              f"{row['min_ms']:>7.1f}{row['max_ms']:>7.1f}")
    ok = "met" if rows[0]["median_ms"] <= GOAL_MS else "NOT met"
    print(f"goal: edit → re-planned curves drawn, median ≤ {GOAL_MS:g} ms ({ok}: "
          f"{rows[0]['median_ms']:.1f} ms)")
    ws = live_rows[0]
    ok = "met" if ws["median_ms"] <= LIVE_GOAL_MS else "NOT met"
    print(f"goal: live mode, scrub → pose at the virtual servos over the WebSocket, median ≤ "
          f"{LIVE_GOAL_MS:g} ms ({ok}: {ws['median_ms']:.1f} ms acknowledged)")
    return rows + live_rows


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)

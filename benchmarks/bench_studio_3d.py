"""The studio's 3D view: playback frames per second in headless Chromium (issue 14: ≥ 50 fps
for desk6 and for a mesh arm).

Debian's Chromium, headless, with WebGL on the CPU (this machine has no GPU) in its two
renderers: SwiftShader (Chromium's own, its default here) and Mesa's llvmpipe (the
machine's GL driver, through ANGLE). The clip is ``examples/wave.toml``, on two arms:

- **desk6**: the built-in arm, 20 primitive geoms (boxes and cylinders);
- **desk6 meshes**: the same arm with every box a mesh geom, a rounded box of 1,984
  triangles (MuJoCo's ``make_supersphere``), 25,792 mesh triangles in all.

First the studio itself, the figure the goal is judged on: ``inbetween studio`` serving the
clip on the arm, its page at 1440x900 (the 3D pane about 430x550), played with loop on as
Space plays it; frames the 3D view drew per second (the page also moves its graph, dope
sheet and timeline playheads in those frames), the median of three runs (their range in the
triangles column: the machine is shared). Then the view alone (``view3d.js`` on the test page
``tests/app/studio/view3d_page.html``, fed the studio session's own Geometry and Plan) at
two canvas sizes, with shadows off (the view's default on a CPU renderer, with no
multisampling and Lambert shading) and forced on:

- **playback fps**: the clip played in real time for a few seconds, each animation frame
  setting the playhead (the view draws on the next one); frames drawn per second of wall
  time. Chromium paces animation frames at 60 Hz, so this is at most about 60.
- **render ms**: one frame drawn and waited for (``gl.readPixels`` of one pixel makes it
  finish), the median of many: a frame's cost without the 60 Hz cap; **unpaced fps** is
  1000 over it.

The ratio is the playback fps over the issue's 50 fps. ``--quick``: desk6 alone, 640x360,
one second. Runs only where Chromium is found (``apt-get install -y chromium``), else says
so and returns no rows. Run: ``python benchmarks/bench_studio_3d.py [--quick]``.
"""

from __future__ import annotations

import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
from functools import partial
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import unquote, urlsplit

import mujoco

from inbetween.models import load_arm
from inbetween.studio import Session, StudioConfig

ROOT = Path(__file__).resolve().parent.parent
STATIC = ROOT / "inbetween" / "studio" / "static"
PAGES = ROOT / "tests" / "app" / "studio"
CLIP = ROOT / "examples" / "wave.toml"
GOAL_FPS = 50.0
MESH_RESOLUTION = 32  # make_supersphere's grid: 1,984 triangles per rounded box
#: Headless Chromium's two CPU renderers: SwiftShader (its default without a GPU) and Mesa's
#: llvmpipe through ANGLE's OpenGL ES backend (the machine's own GL driver, as MuJoCo's EGL).
RENDERERS = {
    "SwiftShader": ["--enable-unsafe-swiftshader", "--ignore-gpu-blocklist"],
    "llvmpipe": ["--use-angle=gl-egl", "--enable-gpu", "--ignore-gpu-blocklist",
                 "--ozone-platform=headless"],
}


def find_chromium() -> str | None:
    env = os.environ.get("INBETWEEN_CHROMIUM")
    if env and Path(env).is_file():
        return env
    return shutil.which("chromium") or shutil.which("chromium-browser")


class _Handler(SimpleHTTPRequestHandler):
    """``/static/…`` from the package's static folder, ``/test/…`` from the test pages."""

    extensions_map = {**SimpleHTTPRequestHandler.extensions_map, ".js": "text/javascript"}

    def translate_path(self, path: str) -> str:
        path = unquote(urlsplit(path).path)
        for prefix, root in (("/static/", STATIC), ("/test/", PAGES)):
            if path.startswith(prefix):
                full = (root / path[len(prefix):]).resolve()
                if full.is_relative_to(root):
                    return str(full)
        return str(PAGES / "__missing__")

    def log_message(self, *args) -> None:
        pass


def mesh_arm(folder: Path) -> tuple[Path, int]:
    """desk6 with every box geom a rounded-box mesh of the box's size: ``(MJCF path,
    triangles in all visual meshes)``."""
    spec = mujoco.MjSpec.from_file(load_arm("desk6").mjcf_path)
    for geom in [g for g in spec.geoms if g.type == mujoco.mjtGeom.mjGEOM_BOX]:
        mesh = spec.add_mesh()
        mesh.name = f"rounded_{geom.name}"
        mesh.make_supersphere(MESH_RESOLUTION, 0.25, 0.25)
        mesh.scale = geom.size
        geom.type = mujoco.mjtGeom.mjGEOM_MESH
        geom.meshname = mesh.name
    model = spec.compile()
    path = folder / "desk6_meshes.xml"
    path.write_text(spec.to_xml())
    return path, int(model.nmeshface)


def session_json(arm: str) -> tuple[str, str]:
    """``(Geometry, Plan)`` JSON texts as the studio serves them, for the wave on ``arm``."""
    session = Session(StudioConfig(clip_path=CLIP, arm=arm))
    return session.geometry_json().decode(), session.plan_json().decode()


_PLAYBACK_JS = """async ([seconds]) => {
  const duration = view.timeRange[1];
  const f0 = view.stats.frames;
  const t0 = performance.now();
  await new Promise(done => {
    const tick = now => {
      const s = (now - t0) / 1000;
      view.setTime(s % duration);
      if (s < seconds) requestAnimationFrame(tick); else done();
    };
    requestAnimationFrame(tick);
  });
  await new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)));
  return { frames: view.stats.frames - f0, seconds: (performance.now() - t0) / 1000 };
}"""

_RENDER_JS = """([n]) => {
  const gl = view.renderer.getContext();
  const px = new Uint8Array(4);
  const duration = view.timeRange[1];
  const ms = [];
  for (let i = 0; i < n + 5; i++) {
    view.setTime((i * 0.037) % duration);
    const t0 = performance.now();
    view.render();
    gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
    if (i >= 5) ms.push(performance.now() - t0);
  }
  return ms;
}"""


_STUDIO_PLAY_JS = """async ([seconds]) => {
  const view = window.studio.view;
  window.studio.store.act.setLoop(true);
  let ticks = 0;
  const count = () => { ticks += 1; if (window.studio.playing) requestAnimationFrame(count); };
  const f0 = view.stats.frames;
  const t0 = performance.now();
  window.studio.play();
  requestAnimationFrame(count);
  await new Promise(r => setTimeout(r, seconds * 1000));
  window.studio.pause();
  const s = (performance.now() - t0) / 1000;
  return { frames: view.stats.frames - f0, ticks, seconds: s,
           width: view.canvas.clientWidth, height: view.canvas.clientHeight, gpu: view.gpu };
}"""


def _measure_studio(browser, arm: str, label: str, renderer: str, seconds: float,
                    repeats: int = 1) -> dict:
    """Playback in the studio itself: ``inbetween studio`` serving the wave on ``arm``, its
    page at 1440x900, Space's play() with loop on; frames the 3D view drew per second (the
    page moves its graph, dope sheet and timeline playheads in the same frames); the median
    of ``repeats`` runs of ``seconds`` each, with the slowest and the fastest."""
    proc = subprocess.Popen([sys.executable, "-m", "inbetween", "studio", str(CLIP), "--arm", arm],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                            cwd=ROOT)
    try:
        url = proc.stdout.readline().strip()
        if not url.startswith("http://127.0.0.1:"):
            raise RuntimeError(f"inbetween studio printed {url!r}, not its URL")
        context = browser.new_context(viewport={"width": 1440, "height": 900})
        page = context.new_page()
        page.goto(url)
        page.wait_for_selector("body[data-ready='1']", timeout=60_000)
        page.wait_for_function("window.studio && window.studio.view")
        runs = [page.evaluate(_STUDIO_PLAY_JS, [seconds]) for _ in range(repeats)]
        context.close()
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    # the median run of `repeats` (the machine is shared: one run may meet a busy neighbour)
    runs.sort(key=lambda o: o["frames"] / o["seconds"])
    out = runs[len(runs) // 2]
    fps = out["frames"] / out["seconds"]
    return {"case": f"{label}, studio page ({out['width']}x{out['height']})",
            "renderer": renderer, "gpu": out["gpu"]["name"], "software": out["gpu"]["software"],
            "arm": label, "shadows": False, "width": out["width"], "height": out["height"],
            "studio_page": True, "triangles_drawn": None, "playback_fps": fps,
            "page_fps": out["ticks"] / out["seconds"], "render_ms": None, "render_ms_p90": None,
            "runs_fps": [r["frames"] / r["seconds"] for r in runs],
            "unpaced_fps": None, "ratio_to_goal": fps / GOAL_FPS}


def _measure(browser, base: str, case: dict, seconds: float, n_render: int) -> dict:
    context = browser.new_context(viewport={"width": case["width"], "height": case["height"]})
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(base + "/test/view3d_page.html")
    page.wait_for_function("window.ready === true")
    notes = page.evaluate("""([g, p, shadows]) => window.start(JSON.parse(g), JSON.parse(p),
                                                             { shadows })""",
                          [case["geometry"], case["plan"], case["shadows"]])
    page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
    triangles = page.evaluate("() => view.renderer.info.render.triangles")
    gpu = page.evaluate("() => view.gpu")
    play = page.evaluate(_PLAYBACK_JS, [seconds])
    ms = page.evaluate(_RENDER_JS, [n_render])
    context.close()
    if errors or notes:
        raise RuntimeError(f"{case['arm']}: the page reported {errors or notes}")
    fps = play["frames"] / play["seconds"]
    render_ms = statistics.median(ms)
    return {"case": f"{case['arm']}, {case['width']}x{case['height']}, shadows "
                    f"{'on' if case['shadows'] else 'off'}", "renderer": case["renderer"],
            "gpu": gpu["name"], "software": gpu["software"],
            "arm": case["arm"], "shadows": case["shadows"], "width": case["width"],
            "height": case["height"], "studio_page": False, "triangles_drawn": triangles,
            "playback_fps": fps, "render_ms": render_ms,
            "render_ms_p90": sorted(ms)[int(0.9 * (len(ms) - 1))],
            "unpaced_fps": 1000.0 / render_ms, "ratio_to_goal": fps / GOAL_FPS}


def main(quick: bool = False) -> list[dict]:
    chromium = find_chromium()
    if chromium is None:
        print("studio 3D: no Chromium found (apt-get install -y chromium); not measured")
        return []
    from playwright.sync_api import sync_playwright

    sizes = [(640, 360)] if quick else [(640, 480), (1280, 720)]
    seconds, n_render = (1.0, 20) if quick else (4.0, 40)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        arms = [("desk6", "desk6")]
        n_tri = 0
        if not quick:
            path, n_tri = mesh_arm(Path(tmp))
            arms.append(("desk6 meshes", str(path)))
        cases = []
        for label, arm in arms:
            geometry, plan = session_json(arm)
            for width, height in sizes:
                for shadows in ((False,) if quick else (False, True)):
                    cases.append({"arm": label, "geometry": geometry, "plan": plan,
                                  "shadows": shadows, "width": width, "height": height})
        server = ThreadingHTTPServer(("127.0.0.1", 0), partial(_Handler, directory=str(PAGES)))
        threading.Thread(target=server.serve_forever, daemon=True).start()
        base = f"http://127.0.0.1:{server.server_address[1]}"
        try:
            with sync_playwright() as p:
                for renderer, args in RENDERERS.items():
                    browser = p.chromium.launch(executable_path=chromium, headless=True,
                                                args=args)
                    try:
                        for label, arm in arms:
                            rows.append(_measure_studio(browser, arm, label, renderer, seconds,
                                                        1 if quick else 3))
                        for case in cases:
                            rows.append(_measure(browser, base, {**case, "renderer": renderer},
                                                 seconds, n_render))
                    finally:
                        browser.close()
        finally:
            server.shutdown()
    print(f"studio 3D view: {CLIP.name} played in headless Chromium, WebGL on the CPU"
          + (f"; the mesh arm has {n_tri:,} mesh triangles" if n_tri else ""))
    for renderer in RENDERERS:
        gpu = next(r["gpu"] for r in rows if r["renderer"] == renderer)
        print(f"{renderer}: {gpu}")
        print(f"  {'case':<46}{'triangles':>10}{'playback fps':>14}{'render ms':>11}"
              f"{'p90 ms':>8}{'unpaced fps':>13}{'vs 50 fps':>11}")
        for r in (r for r in rows if r["renderer"] == renderer):
            if r["studio_page"]:
                spread = f"({min(r['runs_fps']):.0f}–{max(r['runs_fps']):.0f})"
                print(f"  {r['case']:<46}{spread:>10}{r['playback_fps']:>14.1f}{'—':>11}{'—':>8}"
                      f"{'—':>13}{r['ratio_to_goal']:>10.2f}×")
                continue
            print(f"  {r['case']:<46}{r['triangles_drawn']:>10,}{r['playback_fps']:>14.1f}"
                  f"{r['render_ms']:>11.1f}{r['render_ms_p90']:>8.1f}{r['unpaced_fps']:>13.0f}"
                  f"{r['ratio_to_goal']:>10.2f}×")
    for renderer in RENDERERS:  # in the studio itself, the view's defaults
        mine = [r for r in rows if r["renderer"] == renderer and r["studio_page"]]
        worst = min(mine, key=lambda r: r["playback_fps"])
        ok = "met" if worst["playback_fps"] >= GOAL_FPS else "NOT met"
        print(f"goal: 3D playback ≥ {GOAL_FPS:g} fps in the studio, desk6"
              + (" and the mesh arm" if len(mine) > 1 else "") + f", {renderer}: {ok} "
              f"(slowest: {worst['arm']}, {worst['playback_fps']:.1f} fps = "
              f"{worst['ratio_to_goal']:.2f}× the goal)")
    return rows


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)

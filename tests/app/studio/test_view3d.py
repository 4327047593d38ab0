"""The studio's 3D view (inbetween/studio/static/js/view3d.js) in headless Chromium.

The view is loaded alone on ``view3d_page.html`` (served here with ``/static/`` mapped to the
package's static folder, as the studio's server maps it) and fed the contract's Geometry and
Plan shapes, built from the MJCF below with MuJoCo's own kinematics. Every check reads what
a person would see: screenshot pixels, where a world point lands on the canvas, what the
drag callback receives.

Needs Debian's Chromium (``apt-get install -y chromium``) and Playwright for Python (the
test extra); the browser is conftest's ``studio_browser`` (skipped where either is missing,
failed instead under ``INBETWEEN_REQUIRE_BROWSER=1``).
"""

from __future__ import annotations

import io
import json
import threading
from collections.abc import Iterator
from functools import partial
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import unquote, urlsplit

import mujoco
import numpy as np
import pytest

import inbetween
from inbetween.models.loader import home_qpos
from inbetween.models.visual import geom_rgba

ROOT = Path(__file__).resolve().parents[3]
STATIC = (ROOT / "inbetween" / "studio" / "static").resolve()   # a link in the wheel run
HERE = Path(__file__).resolve().parent
PAGE = "/test/view3d_page.html"
BACKGROUND = (0x2B, 0x2D, 0x31)  # view3d.js COLORS.background
PATH_RGB = (0x4F, 0xC3, 0xF7)  # COLORS.path
VIOLATION_RGB = (0xFF, 0x45, 0x3A)  # COLORS.violation
WIDTH, HEIGHT = 800, 600

_TYPES = {int(getattr(mujoco.mjtGeom, f"mjGEOM_{name.upper()}")): name
          for name in ("box", "sphere", "capsule", "cylinder", "ellipsoid", "plane", "mesh")}


# -- the contract's Geometry and Plan, from an MJCF ------------------------------------------


def geometry_json(m: mujoco.MjModel) -> dict:
    """The contract's Geometry of a compiled model: visual geoms only (group 0-2, not fully
    transparent, as the glTF exporter), each in its body's frame; meshes with their vertices
    (the mesh's frame, which MuJoCo's geom pos/quat place) and triangles."""
    bodies = [m.body(b).name or f"body{b}" for b in range(m.nbody)]
    geoms = []
    for g in range(m.ngeom):
        rgba = geom_rgba(m, g)
        kind = _TYPES.get(int(m.geom_type[g]))
        if m.geom_group[g] >= 3 or rgba[3] <= 0 or kind is None:
            continue
        geom = {"body": bodies[m.geom_bodyid[g]], "type": kind, "name": m.geom(g).name,
                "size": m.geom_size[g].tolist(), "pos": m.geom_pos[g].tolist(),
                "quat_wxyz": m.geom_quat[g].tolist(), "rgba": list(rgba)}
        if kind == "mesh":
            k = int(m.geom_dataid[g])
            v0, nv = m.mesh_vertadr[k], m.mesh_vertnum[k]
            f0, nf = m.mesh_faceadr[k], m.mesh_facenum[k]
            geom["vertices"] = m.mesh_vert[v0:v0 + nv].tolist()
            geom["faces"] = m.mesh_face[f0:f0 + nf].tolist()
        geoms.append(geom)
    return {"bodies": bodies, "geoms": geoms}


def body_poses(m: mujoco.MjModel, joint_names, q: np.ndarray) -> np.ndarray:
    """``world_from_body`` of every body at every sample: ``(n, nbody, 7)`` as
    ``x, y, z, qw, qx, qy, qz``; ``q (n, n_joints)`` rad over ``joint_names``, the other
    joints at home."""
    d = mujoco.MjData(m)
    qpos = home_qpos(m)
    adr = [int(m.jnt_qposadr[m.joint(name).id]) for name in joint_names]
    out = np.empty((len(q), m.nbody, 7))
    for i, row in enumerate(q):
        qpos[adr] = row
        d.qpos[:] = qpos
        mujoco.mj_kinematics(m, d)
        out[i, :, :3] = d.xpos
        out[i, :, 3:] = d.xquat
    return out


def plan_json(clip_path: Path | str, arm_name: str = "desk6", *, model=None,
              violations=()) -> dict:
    """The contract's Plan of a clip on an arm (``model`` overrides the arm's MJCF for the
    body poses, e.g. the same arm with mesh geoms); at most 2000 samples."""
    arm = inbetween.load_arm(arm_name)
    clip = inbetween.load_clip(clip_path)
    traj = inbetween.plan(clip, arm)
    step = max(1, int(np.ceil(len(traj.t) / 2000)))
    t, q = traj.t[::step], traj.q[::step]
    m = model if model is not None else mujoco.MjModel.from_xml_path(arm.mjcf_path)
    poses = body_poses(m, arm.joint_names, q)
    ee = arm.chain.fk(q)[:, :3, 3]
    keys = [list(k.position_m) for k in clip.effector.keys] if clip.effector else []
    return {"t_s": t.tolist(), "q_deg": np.degrees(q).tolist(), "ee_path_m": ee.tolist(),
            "key_ee_m": keys, "violations": list(violations),
            "body_names": [m.body(b).name or f"body{b}" for b in range(m.nbody)],
            "body_poses": poses.tolist()}


def desk6_model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(inbetween.load_arm("desk6").mjcf_path)


# -- the page, served -------------------------------------------------------------------------


class _Handler(SimpleHTTPRequestHandler):
    """``/static/…`` from the package's static folder, ``/test/…`` from this folder."""

    extensions_map = {**SimpleHTTPRequestHandler.extensions_map, ".js": "text/javascript",
                      ".html": "text/html", ".md": "text/plain"}

    def translate_path(self, path: str) -> str:
        path = unquote(urlsplit(path).path)
        for prefix, root in (("/static/", STATIC), ("/test/", HERE)):
            if path.startswith(prefix):
                full = (root / path[len(prefix):]).resolve()
                if full.is_relative_to(root):
                    return str(full)
        return str(HERE / "__missing__")

    def log_message(self, *args) -> None:
        pass


def serve_pages() -> tuple[ThreadingHTTPServer, str]:
    """A file server on 127.0.0.1 (a free port) in a daemon thread; ``(server, base URL)``."""
    server = ThreadingHTTPServer(("127.0.0.1", 0), partial(_Handler, directory=str(HERE)))
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server, f"http://127.0.0.1:{server.server_address[1]}"


@pytest.fixture(scope="module")
def view3d_base() -> Iterator[str]:
    server, base = serve_pages()
    yield base
    server.shutdown()


@pytest.fixture()
def page(studio_context, view3d_base):
    """The test page, loaded, a new page of conftest's browser context (``studio_browser``
    skips where no Chromium is found). The test fails if the page reported an error."""
    pg = studio_context.new_page()
    pg.set_viewport_size({"width": WIDTH, "height": HEIGHT})
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.on("console", lambda msg: errors.append(msg.text) if msg.type == "error" else None)
    requests: list[str] = []
    pg.on("request", lambda r: requests.append(r.url))
    pg.goto(view3d_base + PAGE)
    pg.wait_for_function("window.ready === true")
    yield pg
    pg.close()
    assert not errors, f"the page reported errors: {errors}"
    foreign = [u for u in requests if not u.startswith(view3d_base + "/")]
    assert not foreign, f"the page fetched from elsewhere: {foreign}"  # vendored, no CDN


@pytest.fixture(scope="module")
def desk6_geometry() -> dict:
    return geometry_json(desk6_model())


@pytest.fixture(scope="module")
def pick_plan() -> dict:
    return plan_json(ROOT / "examples" / "pick_place.toml")


@pytest.fixture(scope="module")
def wave_plan() -> dict:
    return plan_json(ROOT / "examples" / "wave.toml")


def start(pg, geometry: dict, plan: dict | None, t_s: float = 0.0) -> list[str]:
    notes = pg.evaluate("([g, p]) => window.start(g, p)", [geometry, plan])
    pg.evaluate("t => view.setTime(t)", t_s)
    settle(pg)
    return notes


def settle(pg) -> None:
    """Wait until the view has rendered what was last asked of it (two animation frames)."""
    pg.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")


def pixels(pg) -> np.ndarray:
    from PIL import Image

    png = pg.locator("#canvas3d").screenshot()
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)


def drawn(img: np.ndarray) -> np.ndarray:
    """Where the picture is not the clear colour."""
    return np.abs(img - np.array(BACKGROUND)).sum(axis=-1) > 12


def near_colour(img: np.ndarray, rgb, tol: int = 40) -> np.ndarray:
    return np.abs(img - np.array(rgb)).max(axis=-1) <= tol


def screen(pg, xyz) -> tuple[float, float]:
    s = pg.evaluate("p => view.screenPosition(p)", list(map(float, xyz)))
    assert s["visible"]
    return s["x"], s["y"]


def body_world(pg, name: str) -> tuple[list[float], list[float]]:
    """A body's position and quaternion (w, x, y, z) in the view now."""
    return pg.evaluate("""n => { const g = view.scene.getObjectByName(n);
        return [g.position.toArray(), [g.quaternion.w, g.quaternion.x, g.quaternion.y,
                                       g.quaternion.z]]; }""", name)


# -- the tests ---------------------------------------------------------------------------------


def test_the_vendored_three_js_is_the_npm_packages_files_unchanged():
    """Every file in vendor/three/ is listed in its README with its sha256, and matches it;
    the licence is there."""
    import hashlib
    import re

    vendor = STATIC / "vendor" / "three"
    listed = dict(re.findall(r"\| `([^`]+)`[^|]*\| `([0-9a-f]{64})` \|",
                             (vendor / "README.md").read_text()))
    present = {p.relative_to(vendor).as_posix() for p in vendor.rglob("*.js")}
    assert present == set(listed) and "build/three.module.js" in present
    for name, digest in listed.items():
        assert hashlib.sha256((vendor / name).read_bytes()).hexdigest() == digest, name
    assert "MIT License" in (vendor / "LICENSE").read_text()
    assert "three.js 0.187.0" in (vendor / "README.md").read_text()


def test_desk6_draws_every_visual_geom(page, desk6_geometry, wave_plan):
    notes = start(page, desk6_geometry, wave_plan)
    assert notes == []
    n_meshes = page.evaluate("""() => { let n = 0;
        view.scene.getObjectByName('arm').traverse(o => { if (o.isMesh) n += 1; }); return n; }""")
    assert n_meshes == len(desk6_geometry["geoms"]) > 10
    img = pixels(page)
    assert img.shape[:2] == (HEIGHT, WIDTH)
    assert 0.05 < drawn(img).mean() < 0.98  # the arm and its floor, not a blank or full canvas
    # the arm's dark servos are in the picture where MuJoCo puts their bodies
    m = desk6_model()
    poses = np.array(wave_plan["body_poses"][0])
    for body in ("link1", "upper_arm", "forearm"):
        x, y = screen(page, poses[m.body(body).id, :3])
        patch = img[int(y) - 3:int(y) + 4, int(x) - 3:int(x) + 4]
        assert drawn(patch).all() and not near_colour(patch, BACKGROUND, 6).any()


def test_every_geom_type_draws_where_mujoco_puts_it(page):
    xml = """<mujoco><asset><mesh name="tet" vertex="0 0 0  .06 0 0  0 .06 0  0 0 .06"/></asset>
    <worldbody><geom type="plane" size=".5 .5 .01" rgba=".8 .8 .8 1"/>
      <body name="b" pos="0 0 .1">
        <geom type="box" size=".03 .03 .03" pos="-.2 0 0" rgba="1 0 0 1"/>
        <geom type="sphere" size=".03" pos="-.1 0 0" rgba="0 1 0 1"/>
        <geom type="capsule" size=".02 .04" pos="0 0 0" rgba="0 0 1 1"/>
        <geom type="cylinder" size=".03 .03" pos=".1 0 0" rgba="1 1 0 1"/>
        <geom type="ellipsoid" size=".02 .03 .04" pos=".2 0 0" rgba="1 0 1 1"/>
        <geom type="mesh" mesh="tet" pos="0 .15 0" rgba="0 1 1 1"/>
        <geom type="box" size=".5 .5 .5" group="3"/>
      </body></worldbody></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    geometry = geometry_json(m)
    assert [g["type"] for g in geometry["geoms"]] == [
        "plane", "box", "sphere", "capsule", "cylinder", "ellipsoid", "mesh"]
    pose = np.concatenate([d.xpos, d.xquat], axis=1)
    plan = {"t_s": [0.0, 1.0], "ee_path_m": [], "key_ee_m": [], "violations": [],
            "body_names": ["world", "b"], "body_poses": [pose.tolist()] * 2}
    assert start(page, geometry, plan) == []
    page.evaluate("() => view.frameArm()")
    settle(page)
    img = pixels(page)
    for g in range(1, m.ngeom - 1):  # every shape but the floor and the collision box
        centre = d.geom_xpos[g] if m.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH else (
            d.geom_xpos[g] + d.geom_xmat[g].reshape(3, 3) @ m.mesh_vert[:4].mean(axis=0))
        x, y = screen(page, centre)
        rgb = np.array(m.geom_rgba[g, :3]) * 255
        patch = img[int(y) - 2:int(y) + 3, int(x) - 2:int(x) + 3]
        # lit and shaded, the geom's own hue dominates where it is drawn
        assert np.argsort(patch.reshape(-1, 3).mean(axis=0))[-1] in np.flatnonzero(rgb > 0), (
            f"geom {g} ({geometry['geoms'][g]['type']}) not seen at {x:.0f},{y:.0f}")
        assert not near_colour(patch, (204, 204, 204), 10).all()


def test_the_floor_drawn_unlit_on_the_cpu_looks_as_a_lit_one(page, desk6_geometry, wave_plan):
    """On a CPU renderer the world's floor plane is drawn unlit in the colour Lambert's
    shading gives it; relit by three's own Lambert shader, no pixel changes."""
    start(page, desk6_geometry, wave_plan)
    software, kind = page.evaluate("""() => [view.gpu.software,
        view.scene.getObjectByName('floor').material.type]""")
    assert kind == ("MeshBasicMaterial" if software else "MeshStandardMaterial")
    if not software:
        return
    flat = pixels(page)
    page.evaluate("""async () => { const THREE = await import('three');
        const floor = view.scene.getObjectByName('floor');
        floor.material = new THREE.MeshLambertMaterial({ color: floor.userData.albedo });
        view.render(); }""")
    settle(page)
    lit = pixels(page)
    assert np.abs(flat - lit).max() <= 2
    assert near_colour(lit[-5:, :], (231, 231, 217), 4).mean() > 0.5  # the floor is in view


def test_shadows_darken_the_floor_under_the_arm(page, desk6_geometry, wave_plan):
    shaded = []
    for shadows in (False, True):
        page.evaluate("([g, p, s]) => { window.start(g, p, { shadows: s }); view.setTime(0); }",
                      [desk6_geometry, wave_plan, shadows])
        settle(page)
        shaded.append(pixels(page).sum(axis=-1))
    darker = shaded[1] < shaded[0] - 60
    assert 0.002 < darker.mean() < 0.2  # a shadow: some of the floor, not the whole picture
    assert (shaded[1] > shaded[0] + 60).mean() < 0.001  # and nothing got lighter


def test_set_time_poses_the_arm_between_samples_and_changes_the_picture(page, desk6_geometry,
                                                                         wave_plan):
    start(page, desk6_geometry, wave_plan, t_s=0.0)
    before = pixels(page)
    page.evaluate("t => view.setTime(t)", 2.0)
    settle(page)
    after = pixels(page)
    assert (np.abs(after - before).sum(axis=-1) > 30).mean() > 0.005
    # halfway between two samples: positions halfway, rotations slerped halfway
    t = np.array(wave_plan["t_s"])
    k = int(np.searchsorted(t, 1.0))
    page.evaluate("t => view.setTime(t)", float((t[k] + t[k + 1]) / 2))
    m = desk6_model()
    b = m.body("wrist_pitch_link").id  # five joints from the world: turns and moves
    pa, pb = np.array(wave_plan["body_poses"][k][b]), np.array(wave_plan["body_poses"][k + 1][b])
    pos, quat = body_world(page, m.body(b).name)
    np.testing.assert_allclose(pos, (pa[:3] + pb[:3]) / 2, atol=1e-9)
    qa, qb = pa[3:], pb[3:] * np.sign(pa[3:] @ pb[3:])
    half = (qa + qb) / np.linalg.norm(qa + qb)  # slerp at one half
    np.testing.assert_allclose(np.array(quat) * np.sign(np.array(quat) @ half), half, atol=1e-6)
    # clamped to the clip at both ends
    page.evaluate("() => view.setTime(99)")
    pos, _ = body_world(page, m.body(b).name)
    np.testing.assert_allclose(pos, wave_plan["body_poses"][-1][b][:3], atol=1e-9)


def test_the_effector_path_is_drawn_with_its_keys_and_violations_in_red(page, desk6_geometry,
                                                                       pick_plan):
    start(page, desk6_geometry, pick_plan)
    img = pixels(page)
    path = np.array(pick_plan["ee_path_m"])
    t = np.array(pick_plan["t_s"])
    keys = np.array(pick_plan["key_ee_m"])
    far_from_keys = [i for i in range(0, len(path), 25)
                     if np.linalg.norm(keys - path[i], axis=1).min() > 0.02]
    assert len(far_from_keys) > 5
    for i in far_from_keys:
        x, y = screen(page, path[i])
        patch = img[int(y) - 2:int(y) + 3, int(x) - 2:int(x) + 3]
        assert near_colour(patch, PATH_RGB).any(), f"no path at sample {i} ({x:.0f},{y:.0f})"
    for key in keys:  # the key markers: light discs over the arm
        x, y = screen(page, key)
        assert near_colour(img[int(y) - 1:int(y) + 2, int(x) - 1:int(x) + 2], (245, 245, 245), 30).all()
    # a violation's span turns red, the rest stays blue
    bad = {**pick_plan, "violations": [{"kind": "velocity", "joint": "base_yaw", "t0_s": 2.0,
                                        "t1_s": 3.0, "worst": 1, "limit": 0.5, "message": "x"}]}
    page.evaluate("p => view.setPlan(p)", bad)
    settle(page)
    img = pixels(page)
    inside = [i for i in far_from_keys if 2.0 <= t[i] <= 3.0]
    outside = [i for i in far_from_keys if not 1.9 <= t[i] <= 3.1]
    assert inside and outside
    for i, colour in [(i, VIOLATION_RGB) for i in inside] + [(i, PATH_RGB) for i in outside]:
        x, y = screen(page, path[i])
        assert near_colour(img[int(y) - 2:int(y) + 3, int(x) - 2:int(x) + 3], colour).any()


def test_dragging_the_handle_reports_the_keys_new_position(page, desk6_geometry, pick_plan):
    start(page, desk6_geometry, pick_plan)
    page.evaluate("() => view.setSelectedKeys([3])")
    settle(page)
    assert page.evaluate("() => view.handleKey") == 3
    key = np.array(pick_plan["key_ee_m"][3])
    x, y = screen(page, key)
    page.mouse.move(x, y)
    page.mouse.down()
    for step in range(1, 11):  # the centre of the gizmo moves the key in the view's plane
        page.mouse.move(x + 6 * step, y - 3 * step)
    page.mouse.up()
    settle(page)
    drags = page.evaluate("() => window.drags")
    assert len(drags) == 1 and drags[0]["index"] == 3
    moved = np.array(drags[0]["xyz"])
    assert np.linalg.norm(moved - key) > 0.01
    x1, y1 = screen(page, moved)  # where the pointer left it
    assert abs(x1 - (x + 60)) < 4 and abs(y1 - (y - 30)) < 4
    assert page.evaluate("() => window.dragging.length") >= 5
    # the marker stays there while the edit is accepted, and the camera did not orbit
    img = pixels(page)
    assert near_colour(img[int(y1) - 1:int(y1) + 2, int(x1) - 1:int(x1) + 2], (255, 176, 0), 40).all()
    assert screen(page, key) == pytest.approx((x, y), abs=0.5)


def test_a_refused_drag_puts_the_key_back(page, desk6_geometry, pick_plan):
    start(page, desk6_geometry, pick_plan)
    page.evaluate("() => { window.acceptDrag = false; view.setSelectedKeys([2]); }")
    settle(page)
    key = np.array(pick_plan["key_ee_m"][2])
    x, y = screen(page, key)
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 25, y + 5)
    page.mouse.move(x + 50, y + 10)
    page.mouse.up()
    settle(page)
    assert page.evaluate("() => window.drags.length") == 1
    marker = page.evaluate("""() => view.scene.children.flatMap(c => c.children)
        .find(o => o.userData && o.userData.keyIndex === 2).position.toArray()""")
    np.testing.assert_allclose(marker, key, atol=1e-9)


def test_clicking_a_key_marker_selects_it(page, desk6_geometry, pick_plan):
    start(page, desk6_geometry, pick_plan)
    assert page.evaluate("() => view.handleKey") == -1
    x, y = screen(page, pick_plan["key_ee_m"][5])
    page.mouse.click(x, y)
    settle(page)
    assert page.evaluate("() => view.handleKey") == 5


def test_frame_arm_brings_the_arm_back_into_view(page, desk6_geometry, wave_plan):
    start(page, desk6_geometry, wave_plan)
    framed = drawn(pixels(page)).mean()
    page.evaluate("""() => { view.camera.position.multiplyScalar(40);
        view.controls.target.set(3, 3, 0); view.controls.update(); }""")
    settle(page)
    lost = pixels(page)
    page.evaluate("() => view.frameArm()")
    settle(page)
    again = pixels(page)
    assert drawn(lost).mean() < 0.5 * framed
    assert drawn(again).mean() == pytest.approx(framed, rel=0.3)


def test_renders_on_demand(page, desk6_geometry, wave_plan):
    start(page, desk6_geometry, wave_plan)
    frames = page.evaluate("() => view.stats.frames")
    page.wait_for_timeout(300)
    assert page.evaluate("() => view.stats.frames") == frames  # still: no frames drawn
    page.evaluate("() => { for (let i = 0; i < 10; i++) view.setTime(i / 10); }")
    settle(page)
    assert page.evaluate("() => view.stats.frames") == frames + 1  # ten changes, one frame


def test_dispose_releases_the_view(page, desk6_geometry, wave_plan):
    start(page, desk6_geometry, wave_plan)
    page.evaluate("() => view.dispose()")
    frames = page.evaluate("() => view.stats.frames")
    page.mouse.move(WIDTH / 2, HEIGHT / 2)
    page.mouse.down()
    page.mouse.move(WIDTH / 2 + 80, HEIGHT / 2)
    page.mouse.up()
    page.evaluate("() => view.setTime(1)")
    settle(page)
    assert page.evaluate("() => view.stats.frames") == frames
    assert page.evaluate("() => view.renderer.info.memory.geometries") == 0


# -- what the studio's server sends ----------------------------------------------------------


def mesh_desk6(folder: Path, resolution: int = 16) -> tuple[Path, mujoco.MjModel]:
    """desk6 with every box geom a mesh (a rounded box of the box's size, MuJoCo's
    ``make_supersphere``): an MJCF file and its model."""
    spec = mujoco.MjSpec.from_file(inbetween.load_arm("desk6").mjcf_path)
    for geom in [g for g in spec.geoms if g.type == mujoco.mjtGeom.mjGEOM_BOX]:
        mesh = spec.add_mesh()
        mesh.name = f"rounded_{geom.name}"
        mesh.make_supersphere(resolution, 0.25, 0.25)
        mesh.scale = geom.size
        geom.type = mujoco.mjtGeom.mjGEOM_MESH
        geom.meshname = mesh.name
    path = folder / "desk6_meshes.xml"
    path.write_text(spec.to_xml())
    return path, mujoco.MjModel.from_xml_path(str(path))


def session_start(pg, arm: str | None = None, t_s: float = 0.0) -> tuple[dict, dict]:
    """The studio's own Geometry and Plan (``/api/geometry``, ``/api/state``'s plan) of
    pick_place, drawn; returns them."""
    from inbetween.studio import Session, StudioConfig

    session = Session(StudioConfig(clip_path=ROOT / "examples" / "pick_place.toml", arm=arm))
    geometry = json.loads(session.geometry_json())
    plan = json.loads(session.plan_json())
    assert start(pg, geometry, plan, t_s) == []
    return geometry, plan


def test_the_studios_geometry_and_plan_draw_the_arm_where_mujoco_has_it(page):
    geometry, plan = session_start(page, t_s=2.5)
    n_meshes = page.evaluate("""() => { let n = 0;
        view.scene.getObjectByName('arm').traverse(o => { if (o.isMesh) n += 1; }); return n; }""")
    assert n_meshes == len(geometry["geoms"])
    m = desk6_model()
    d = mujoco.MjData(m)
    arm = inbetween.load_arm("desk6")
    q = np.radians(np.array(plan["q_deg"])[np.searchsorted(plan["t_s"], 2.5)])
    d.qpos[:] = home_qpos(m)
    d.qpos[[m.jnt_qposadr[m.joint(j).id] for j in arm.joint_names]] = q
    mujoco.mj_kinematics(m, d)
    for name in plan["body_names"]:
        if name == "world":
            continue
        pos, _ = body_world(page, name)
        np.testing.assert_allclose(pos, d.xpos[m.body(name).id], atol=2e-4)
    img = pixels(page)
    for key in plan["key_ee_m"]:
        x, y = screen(page, key)
        assert near_colour(img[int(y) - 1:int(y) + 2, int(x) - 1:int(x) + 2], (245, 245, 245), 30).all()


def test_a_mesh_arm_from_the_studio_draws_its_meshes(page, tmp_path):
    path, m = mesh_desk6(tmp_path)
    geometry, plan = session_start(page, arm=str(path))
    meshes = [g for g in geometry["geoms"] if g["type"] == "mesh"]
    assert len(meshes) == 13 and all(len(g["faces"]) > 400 for g in meshes)
    img = pixels(page)
    assert 0.05 < drawn(img).mean() < 0.98
    d = mujoco.MjData(m)
    arm = inbetween.load_arm(str(path))
    d.qpos[:] = home_qpos(m)
    d.qpos[[m.jnt_qposadr[m.joint(j).id] for j in arm.joint_names]] = np.radians(plan["q_deg"][0])
    mujoco.mj_kinematics(m, d)
    seen = 0
    for g in range(m.ngeom):
        if m.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH:
            continue
        k = m.geom_dataid[g]
        centre = d.geom_xpos[g] + d.geom_xmat[g].reshape(3, 3) @ m.mesh_vert[
            m.mesh_vertadr[k]:m.mesh_vertadr[k] + m.mesh_vertnum[k]].mean(axis=0)
        x, y = screen(page, centre)
        patch = img[int(y) - 1:int(y) + 2, int(x) - 1:int(x) + 2]
        seen += bool(drawn(patch).all() and not near_colour(patch, (217, 217, 204), 12).any())
    assert seen >= 10  # a few parts hide behind others from this side


def test_a_dense_mesh_arm_is_drawn_simplified_on_the_cpu_and_looks_the_same(page, tmp_path):
    """An arm of more mesh triangles than a CPU renderer draws by default (6,000), from the
    studio's session: drawn as it is without a limit, simplified within a budget, and the
    picture the same. (Its playback fps, on denser meshes, is benchmarks/bench_studio_3d.py.)"""
    from inbetween.studio import Session, StudioConfig

    path, _ = mesh_desk6(tmp_path, resolution=24)            # 13 rounded boxes, 14,352 triangles
    session = Session(StudioConfig(clip_path=ROOT / "examples" / "wave.toml", arm=str(path)))
    geometry, plan = json.loads(session.geometry_json()), json.loads(session.plan_json())
    source = sum(len(g["faces"]) for g in geometry["geoms"] if g["type"] == "mesh")
    assert source == 14_352
    pictures, counts = {}, {}
    for budget in (None, 1e9, 6000, 3000):
        options = {} if budget is None else {"meshTriangles": budget}
        assert page.evaluate("([g, p, o]) => window.start(g, p, o)",
                             [geometry, plan, options]) == []
        page.evaluate("t => view.setTime(t)", 1.3)
        settle(page)
        counts[budget] = page.evaluate("() => view.meshTriangles")
        pictures[budget] = pixels(page)
    assert counts[1e9] == {"source": source, "drawn": source}          # no limit: as it is
    for budget in (6000, 3000):
        drawn_n = counts[budget]["drawn"]
        assert counts[budget]["source"] == source and 0.5 * budget < drawn_n <= budget + 13 * 48
        # the same picture but for a few pixels along the rounded edges
        differs = np.abs(pictures[budget] - pictures[1e9]).max(axis=-1) > 60
        assert differs.mean() < 0.01, (budget, differs.mean())
        assert drawn(pictures[budget]).mean() == pytest.approx(drawn(pictures[1e9]).mean(), abs=0.005)
    software = page.evaluate("() => view.gpu.software")
    assert counts[None] == (counts[6000] if software else counts[1e9])  # the CPU's default

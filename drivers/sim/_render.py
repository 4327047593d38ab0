"""Pictures of the simulated arm: an offscreen GIF with the end-effector path, or the viewer.

Offscreen rendering needs an OpenGL context without a display: MuJoCo's EGL backend
(``MUJOCO_GL=egl``), which ``drivers/__init__.py`` selects before mujoco is first imported.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
from PIL import Image, ImageDraw

from inbetween.drivers.errors import DriverError  # noqa: E402
from inbetween.planner.arm import Arm  # noqa: E402

from ._types import SimResult  # noqa: E402

__all__ = ["check_display", "frame_times", "has_display", "render_frames", "render_gif", "view"]

_PATH_RGBA = np.array([1.0, 0.45, 0.1, 1.0], dtype=np.float32)
_AHEAD_RGBA = np.array([0.25, 0.45, 0.95, 1.0], dtype=np.float32)
_MAX_SEGMENTS = 150


def has_display() -> bool:
    """Whether an interactive window can be opened (a display on Linux; always elsewhere).

    Returns:
        True when ``DISPLAY`` or ``WAYLAND_DISPLAY`` is set, or the platform is not Linux.
    """
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def check_display() -> None:
    """A one-line ``DriverError`` unless an interactive window can be opened."""
    if not has_display():
        raise DriverError("--view needs a display (DISPLAY is not set); use --gif to render "
                          "the motion offscreen instead")


def frame_times(sim_result: SimResult, fps: float) -> np.ndarray:
    """The frame times of a run at ``fps``: ``floor(duration·fps) + 1`` frames, s."""
    t = sim_result.times_s
    n = int(np.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
    return t[0] + np.arange(n) / fps


def _load(sim_result: SimResult) -> mujoco.MjModel:
    """The run's model, with a light sky added when it has none (black is hard to read)."""
    try:
        spec = mujoco.MjSpec.from_file(sim_result.mjcf_path)
        if not any(t.type == mujoco.mjtTexture.mjTEXTURE_SKYBOX for t in spec.textures):
            spec.add_texture(name="_inbetween_sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                             builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
                             rgb1=[0.95, 0.96, 1.0], rgb2=[0.55, 0.65, 0.8], width=64, height=64)
        m = spec.compile()
    except (ValueError, RuntimeError, OSError) as e:
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise DriverError(f"{sim_result.mjcf_path}: cannot load the model to render: "
                          f"{first}") from None
    # software GL (EGL on a server) spends most of a frame on a big shadow map
    m.vis.quality.shadowsize = min(int(m.vis.quality.shadowsize), 1024)
    return m


def _ee_positions(m: mujoco.MjModel, ee: str | None, qpos: np.ndarray) -> np.ndarray:
    """World positions ``(k, 3)`` of the end effector (site, else body, else the last body)."""
    d = mujoco.MjData(m)
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, ee) if ee else -1
    body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, ee) if ee and site < 0 else -1
    if site < 0 and body < 0:
        body = m.nbody - 1
    out = np.empty((qpos.shape[0], 3))
    for i, row in enumerate(qpos):
        d.qpos[:] = row
        mujoco.mj_kinematics(m, d)
        out[i] = d.site_xpos[site] if site >= 0 else d.xpos[body]
    return out


def _camera(m: mujoco.MjModel, qpos: np.ndarray, path: np.ndarray) -> mujoco.MjvCamera:
    """A free camera framing every body and the end-effector path over the run."""
    d = mujoco.MjData(m)
    pts = [path]
    for row in qpos[:: max(1, qpos.shape[0] // 20)]:
        d.qpos[:] = row
        mujoco.mj_kinematics(m, d)
        pts.append(d.xpos[1:].copy())
    pts = np.concatenate(pts)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = (lo + hi) / 2
    radius = max(0.5 * float(np.linalg.norm(hi - lo)), 0.1)
    fovy = np.radians(float(m.vis.global_.fovy))
    cam.distance = 1.15 * radius / np.sin(fovy / 2)
    cam.azimuth = 135.0
    cam.elevation = -25.0
    return cam


def _add_path(scene: mujoco.MjvScene, path: np.ndarray, done: int, width_px: float) -> None:
    """Draw the path as lines (cheap in software GL, unlike capsules): travelled part
    bright, the rest faint."""
    for i in range(path.shape[0] - 1):
        if scene.ngeom >= scene.maxgeom:
            return
        g = scene.geoms[scene.ngeom]
        rgba = _PATH_RGBA if i < done else _AHEAD_RGBA
        mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3),
                            np.eye(3).reshape(-1), rgba)
        mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_LINE, width_px, path[i], path[i + 1])
        g.emission, g.specular, g.shininess = 0.7, 0.0, 0.0  # flat colour, not washed out
        g.category = mujoco.mjtCatBit.mjCAT_DECOR
        scene.ngeom += 1


def render_frames(
    arm: Arm, sim_result: SimResult, *, fps: float = 25, width: int = 480, height: int = 360
) -> list[np.ndarray]:
    """Offscreen RGB frames ``(height, width, 3)`` uint8 of the run at ``fps``.

    Args:
        arm: the arm (``ee`` names the end-effector site or body whose path is drawn).
        sim_result: :func:`drivers.sim.simulate`'s result.
        fps: frames per second; one frame every ``1/fps`` s of the run.
        width, height: pixels.
    Returns:
        ``floor(duration·fps) + 1`` frames, each ``(height, width, 3)`` uint8 RGB.
    """
    m = _load(sim_result)
    if sim_result.qpos.shape[1] != m.nq:
        raise DriverError(f"{sim_result.mjcf_path}: the run has {sim_result.qpos.shape[1]} "
                          f"positions, the model {m.nq}")
    m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), width)
    m.vis.global_.offheight = max(int(m.vis.global_.offheight), height)
    times = frame_times(sim_result, fps)
    idx = np.minimum(np.searchsorted(sim_result.times_s, times - 1e-9), sim_result.times_s.size - 1)
    step = max(1, sim_result.times_s.size // _MAX_SEGMENTS)
    path_idx = np.unique(np.concatenate([np.arange(0, sim_result.times_s.size, step), idx]))
    path = _ee_positions(m, arm.ee, sim_result.qpos[path_idx])
    cam = _camera(m, sim_result.qpos, path)
    width_px = max(2.0, width / 160)
    try:
        renderer = mujoco.Renderer(m, height=height, width=width, max_geom=1000 + path.shape[0])
    except Exception as e:  # the GL backends raise their own error types
        raise DriverError(f"offscreen rendering is not available ({type(e).__name__}: "
                          f"{str(e).splitlines()[0] if str(e) else ''}); set MUJOCO_GL=egl "
                          f"before starting") from None
    d = mujoco.MjData(m)
    frames = []
    with renderer:
        for i in idx:
            d.qpos[:] = sim_result.qpos[i]
            mujoco.mj_forward(m, d)
            renderer.update_scene(d, camera=cam)
            _add_path(renderer.scene, path, int(np.searchsorted(path_idx, i)), width_px)
            frames.append(renderer.render().copy())
    return frames


def render_gif(
    arm: Arm, sim_result: SimResult, path: str | Path, *, fps: float = 25, width: int = 480,
    height: int = 360,
) -> Path:
    """Render the run offscreen to an animated GIF with the end-effector path drawn.

    Args:
        arm: the arm (``ee`` names the end-effector site or body).
        sim_result: :func:`drivers.sim.simulate`'s result.
        path: the GIF to write.
        fps: frames per second; one frame every ``1/fps`` s of the run.
        width, height: pixels.
    Returns:
        the path written (``floor(duration·fps) + 1`` frames).
    """
    frames = render_frames(arm, sim_result, fps=fps, width=width, height=height)
    times = frame_times(sim_result, fps)
    images = []
    for img, t in zip(frames, times, strict=True):
        im = Image.fromarray(img)
        ImageDraw.Draw(im).text((8, 6), f"{arm.name}   t = {t:5.2f} s", fill=(15, 15, 25))
        images.append(im.convert("P", palette=Image.Palette.ADAPTIVE, colors=128))
    p = Path(path)
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        images[0].save(p, save_all=True, append_images=images[1:],
                       duration=round(1000 / fps), loop=0, optimize=False)
    except OSError as e:
        raise DriverError(f"{path}: cannot write the GIF: {e.strerror or e}") from None
    return p


def view(arm: Arm, sim_result: SimResult, *, loop: bool = True) -> None:
    """Play the run in MuJoCo's interactive viewer at real time until the window is closed.

    Raises ``DriverError`` (one line) when there is no display.

    Args:
        arm: the arm simulated.
        sim_result: :func:`drivers.sim.simulate`'s result (its ``qpos`` is replayed).
        loop: start over at the end (False: play once, then return).
    """
    check_display()
    import mujoco.viewer

    m = _load(sim_result)
    d = mujoco.MjData(m)
    try:
        handle = mujoco.viewer.launch_passive(m, d)
    except Exception as e:  # no GL, no window system
        raise DriverError(f"cannot open the viewer: {str(e).splitlines()[0] if str(e) else e}"
                          ) from None
    t = sim_result.times_s - sim_result.times_s[0]
    with handle:
        while handle.is_running():
            start = time.perf_counter()
            for i in range(t.size):
                now = time.perf_counter() - start
                if t[i] < now and i + 1 < t.size:
                    continue
                time.sleep(max(0.0, t[i] - now))
                d.qpos[:] = sim_result.qpos[i]
                mujoco.mj_forward(m, d)
                handle.sync()
                if not handle.is_running():
                    return
            if not loop:
                return

"""Pictures of the simulated arm: offscreen frames framed on the arm and its tool path, written
as an H.264 MP4 or an animated GIF; or the run in MuJoCo's viewer.

Offscreen rendering needs an OpenGL context without a display: MuJoCo's EGL backend
(``MUJOCO_GL=egl``), which ``drivers/__init__.py`` selects before mujoco is first imported.
The MP4 is encoded in process by PyAV (FFmpeg's libraries with libx264, shipped in its wheels).
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import mujoco
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from inbetween.drivers.errors import DriverError  # noqa: E402
from inbetween.planner.arm import Arm  # noqa: E402

from ._types import SimResult  # noqa: E402

__all__ = [
    "GIF_SIZE_PX",
    "MAX_SIDE_PX",
    "MIN_SIDE_PX",
    "VIDEO_SIZE_PX",
    "check_display",
    "check_frame_size",
    "check_video_path",
    "frame_times",
    "has_display",
    "parse_frame_size",
    "render_frames",
    "render_gif",
    "render_video",
    "view",
]

#: The MP4's frame size by default, (width, height) pixels: MuJoCo's own offscreen default.
VIDEO_SIZE_PX = (640, 480)
#: The GIF's frame size by default: smaller, as a GIF costs ~30 kB a frame at 480x360.
GIF_SIZE_PX = (480, 360)
#: The side of a frame, pixels. The upper bound is that of H.264 level 5.1 (4096x2304) and far
#: below the GL renderbuffer limit (16384 on Mesa's llvmpipe); MuJoCo's offscreen buffer
#: (``vis.global.offwidth/offheight``, 640x480 unless the MJCF says more) is raised to the
#: frame in the model copy that is rendered.
MIN_SIDE_PX, MAX_SIDE_PX = 16, 4096

_PATH_RGBA = np.array([1.0, 0.45, 0.1, 1.0], dtype=np.float32)
_AHEAD_RGBA = np.array([0.25, 0.45, 0.95, 1.0], dtype=np.float32)
_MAX_SEGMENTS = 150

#: The views tried: every 15 degrees around, looking 20, 30 or 40 degrees down (MuJoCo's
#: elevation is negative when the camera looks down).
_AZIMUTHS_DEG = np.arange(0.0, 360.0, 15.0)
_ELEVATIONS_DEG = np.array([-20.0, -30.0, -40.0])
#: The framed points reach this share of the frame's half-width or half-height: a margin for
#: the path's line width and the geoms' edges.
_FILL = 0.92
#: The first tie-break between views of equal spread is the view from the tool's side; the last
#: the fixed three-quarter view this module used before views were chosen (azimuth 135 deg,
#: elevation -25 deg).
_TOOL_SIDE_WEIGHT = 0.05
_DEFAULT_VIEW_DEG = (135.0, -25.0)
#: The smallest scene framed, m (a cube's side).
_MIN_FRAMED_M = 0.1
#: The poses framed: every frame's up to this many, else this many evenly spaced (the margin
#: covers the few centimetres a link moves between two of them).
_MAX_FRAMED_POSES = 400
#: The 8 corners of a cube of half-side 1, ``(8, 3)``.
_CUBE_CORNERS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
#: H.264 quality (x264's constant rate factor; 23 is its default, lower is better and larger).
_CRF = 23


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
        raise DriverError("--view needs a display (DISPLAY is not set); use --video to render "
                          "the motion offscreen instead")


def check_frame_size(width_px: int, height_px: int, *, label: str = "frame size") -> None:
    """A one-line ``DriverError`` unless a frame can be rendered and encoded as H.264: whole
    even numbers of pixels (4:2:0 chroma halves each side) from :data:`MIN_SIDE_PX` to
    :data:`MAX_SIDE_PX`.

    Args:
        width_px, height_px: the frame's size, pixels.
        label: what the message starts with (an option's name), before ``WxH``.
    """
    sides = (width_px, height_px)
    if not all(isinstance(v, (int, np.integer)) and MIN_SIDE_PX <= v <= MAX_SIDE_PX and v % 2 == 0
               for v in sides):
        raise DriverError(f"{label} {width_px}x{height_px}: width and height must be even "
                          f"numbers of pixels from {MIN_SIDE_PX} to {MAX_SIDE_PX} (e.g. 640x480)")


def parse_frame_size(text: str, *, label: str = "--video-size") -> tuple[int, int]:
    """A frame size from the command line, checked by :func:`check_frame_size`.

    Args:
        text: ``"WxH"`` in pixels, e.g. ``"640x480"`` (``X`` and spaces around are accepted).
        label: the option's name, which a one-line ``DriverError`` starts with, then ``text``.
    Returns:
        ``(width_px, height_px)``.
    """
    parts = text.strip().lower().split("x")
    try:
        width_px, height_px = (int(v) for v in parts)
    except ValueError:
        raise DriverError(f"{label} {text}: expected WIDTHxHEIGHT in pixels (e.g. 640x480)"
                          ) from None
    check_frame_size(width_px, height_px, label=label)
    return width_px, height_px


def check_video_path(path: str | Path, *, label: str | None = None) -> Path:
    """Check that a video path names an MP4 file (a one-line ``DriverError`` otherwise).

    Args:
        path: the file to write.
        label: an option's name that the message starts with, before the path.
    Returns:
        ``path`` as a ``Path``.
    """
    p = Path(path)
    if p.suffix.lower() != ".mp4":
        where = f"{label} {path}" if label else f"{path}"
        raise DriverError(f"{where}: the video is written as H.264 MP4; name a .mp4 file "
                          f"(or use --gif for an animated GIF)")
    return p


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


def _arm_geom_corners(m: mujoco.MjModel, qpos: np.ndarray) -> np.ndarray:
    """World positions ``(k·g·8, 3)`` of the corners of the bounding boxes of the arm's
    visible geoms (those of bodies other than the world, in the groups MuJoCo draws by
    default, 0-2) at each of the ``k`` rows of ``qpos``. The world's own geoms (the floor, any
    scenery) are left out: the picture is of the arm."""
    drawn = mujoco.MjvOption().geomgroup
    keep = np.flatnonzero((m.geom_bodyid > 0) & (drawn[np.clip(m.geom_group, 0, 5)] != 0))
    if keep.size == 0:
        return np.empty((0, 3))
    aabb = m.geom_aabb[keep]  # (g, 6): centre and half-sizes in the geom's frame
    local = aabb[:, None, :3] + _CUBE_CORNERS[None] * aabb[:, None, 3:]  # (g, 8, 3)
    d = mujoco.MjData(m)
    out = np.empty((qpos.shape[0], keep.size, 8, 3))
    for i, row in enumerate(qpos):
        d.qpos[:] = row
        mujoco.mj_kinematics(m, d)
        rot = d.geom_xmat[keep].reshape(-1, 3, 3)
        out[i] = d.geom_xpos[keep][:, None] + np.einsum("gij,gcj->gci", rot, local)
    return out.reshape(-1, 3)


def _view_axes(azimuth_deg: np.ndarray, elevation_deg: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A free camera's forward, up and right unit vectors, each ``(..., 3)``, for azimuth and
    elevation in degrees, as ``mjv_updateCamera`` sets them (right = forward x up)."""
    az, el = np.radians(azimuth_deg), np.radians(elevation_deg)
    forward = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=-1)
    up = np.stack([-np.sin(el) * np.cos(az), -np.sin(el) * np.sin(az), np.cos(el)], axis=-1)
    return forward, up, np.cross(forward, up)


@dataclass(frozen=True)
class _Fit:
    """The closest camera of each of ``k`` views that keeps the framed points in the frame.

    ``position_m`` ``(k, 3)`` world; ``forward``/``up``/``right`` ``(k, 3)`` unit vectors;
    ``depth_m`` ``(k,)``: the depth of the framed points' centre, the orbit distance."""

    position_m: np.ndarray
    forward: np.ndarray
    up: np.ndarray
    right: np.ndarray
    depth_m: np.ndarray

    def ndc(self, points_m: np.ndarray, tan_half_x: float, tan_half_y: float) -> np.ndarray:
        """``(k, n, 2)`` image coordinates of ``points_m`` ``(n, 3)``: -1..1 left to right and
        bottom to top of the frame, for each view."""
        rel = points_m[None] - self.position_m[:, None]  # (k, n, 3)
        z = np.einsum("knc,kc->kn", rel, self.forward)
        x = np.einsum("knc,kc->kn", rel, self.right) / (tan_half_x * z)
        y = np.einsum("knc,kc->kn", rel, self.up) / (tan_half_y * z)
        return np.stack([x, y], axis=-1)


def _fit_views(points_m: np.ndarray, azimuth_deg: np.ndarray, elevation_deg: np.ndarray, *,
               fovy_deg: float, aspect: float, top: float, znear_m: float) -> _Fit:
    """Place a camera for each view so that ``points_m`` ``(n, 3)`` fill the frame.

    For a camera at ``c = a·right + b·up + s·forward`` a point ``p`` lies in the frame when
    ``lo·t·(f·p − s) <= r·p − a <= hi·t·(f·p − s)`` on each image axis (``t`` the tangent of
    half the field of view): linear in ``(a, s)`` and ``(b, s)``. The largest ``s`` (the
    camera moved in as far as the points allow) is then in closed form per axis,
    ``s = (min(r·p − lo·t·f·p) − max(r·p − hi·t·f·p)) / ((hi − lo)·t)``, the lesser of the two
    axes binds, and the other axis is centred in its slack.

    Args:
        points_m: world points to keep in view, m.
        azimuth_deg, elevation_deg: ``(k,)`` the views, degrees.
        fovy_deg: the vertical field of view, degrees; aspect: width / height.
        top: the highest image coordinate (-1..1) the points may reach (room for a label).
        znear_m: the near clipping distance; every point stays beyond twice it.
    Returns:
        a :class:`_Fit` of ``k`` cameras.
    """
    forward, up, right = _view_axes(azimuth_deg, elevation_deg)
    tan_y = np.tan(np.radians(fovy_deg) / 2)
    f = points_m @ forward.T  # (n, k)
    offsets, limits = [], []
    for axis, tan, lo, hi in ((right, aspect * tan_y, -_FILL, _FILL), (up, tan_y, -_FILL, top)):
        r = points_m @ axis.T
        low, high = (r - hi * tan * f).max(axis=0), (r - lo * tan * f).min(axis=0)
        limits.append((high - low) / ((hi - lo) * tan))
        offsets.append((low, high, lo * tan, hi * tan))
    s = np.minimum(np.minimum(*limits), f.min(axis=0) - 2 * znear_m)
    (a_low, a_high, a_lo, a_hi), (b_low, b_high, b_lo, b_hi) = offsets
    a = 0.5 * ((a_low + a_hi * s) + (a_high + a_lo * s))
    b = 0.5 * ((b_low + b_hi * s) + (b_high + b_lo * s))
    position = a[:, None] * right + b[:, None] * up + s[:, None] * forward
    centre = 0.5 * (points_m.min(axis=0) + points_m.max(axis=0))
    depth = np.maximum(np.einsum("kc,kc->k", centre[None] - position, forward), 2 * znear_m)
    return _Fit(position, forward, up, right, depth)


def _camera(m: mujoco.MjModel, arm_points_m: np.ndarray, path_m: np.ndarray, width: int,
            height: int, top: float = _FILL) -> mujoco.MjvCamera:
    """The free camera that frames the arm's geoms and the tool path over the run.

    Of the views in ``_AZIMUTHS_DEG`` x ``_ELEVATIONS_DEG``, each moved in until the arm's
    geom corners ``arm_points_m`` ``(n, 3)`` and the path ``path_m`` ``(k, 3)`` (m) reach the
    frame's edge on one axis (:func:`_fit_views`), the one that shows the path broadest and
    fills the frame most: the geometric mean of the path's spread (standard deviation) across
    and up the image plus the share of the frame that the bounding box of all the points
    covers, both in frame units. Near-ties go to the view from the tool's side of the arm (the
    path nearer the camera than the arm), exact ties to the old fixed view.
    """
    points = np.concatenate([arm_points_m, path_m])
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    # A box of _MIN_FRAMED_M around the centre: a run that barely moves an arm without geoms
    # is still seen from a distance, not from inside its one point.
    points = np.concatenate([points, centre + 0.5 * _MIN_FRAMED_M * _CUBE_CORNERS])
    extent = float(np.ptp(points, axis=0).max())
    arm_centre = arm_points_m.mean(axis=0) if arm_points_m.size else centre
    fovy_deg = float(m.vis.global_.fovy)
    tan_y, aspect = float(np.tan(np.radians(fovy_deg) / 2)), width / height
    az_all, el_all = (v.ravel() for v in np.meshgrid(_AZIMUTHS_DEG, _ELEVATIONS_DEG))
    best, best_score = None, -np.inf
    for chunk in np.array_split(np.arange(az_all.size), 9):  # (n, views) arrays stay small
        az, el = az_all[chunk], el_all[chunk]
        fit = _fit_views(points, az, el, fovy_deg=fovy_deg, aspect=aspect, top=top,
                         znear_m=float(m.vis.map.znear * m.stat.extent))
        spread = np.sqrt(np.prod(fit.ndc(path_m, aspect * tan_y, tan_y).std(axis=1), axis=-1))
        fill = np.prod(np.ptp(fit.ndc(points, aspect * tan_y, tan_y), axis=1) / 2, axis=-1)
        tool_side = (arm_centre - path_m.mean(axis=0)) @ fit.forward.T / extent
        away = np.hypot((az - _DEFAULT_VIEW_DEG[0] + 180) % 360 - 180, el - _DEFAULT_VIEW_DEG[1])
        score = (np.round(spread + fill, 3) + _TOOL_SIDE_WEIGHT * np.round(tool_side, 2)
                 - 1e-6 * away)
        i = int(np.argmax(score))
        if score[i] > best_score:
            best_score = score[i]
            lookat = fit.position_m[i] + fit.depth_m[i] * fit.forward[i]
            best = (az[i], el[i], fit.depth_m[i], lookat)
    if best is None:  # every view's score was NaN: the points themselves are not finite
        raise DriverError("cannot frame the run: its arm and tool points are not finite")
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.azimuth, cam.elevation, cam.distance = float(best[0]), float(best[1]), float(best[2])
    cam.lookat[:] = best[3]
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


@dataclass(frozen=True)
class _Shot:
    """What a run's frames are made of: the model copy (offscreen buffer raised to the frame),
    the sample index of each frame ``(f,)``, the path's sample indices ``(k,)`` and world
    positions ``(k, 3)`` m, and the camera."""

    model: mujoco.MjModel
    frame_idx: np.ndarray
    path_idx: np.ndarray
    path_m: np.ndarray
    camera: mujoco.MjvCamera


def _label_band(height: int) -> tuple[int, float]:
    """The label's font size, px, and the highest image coordinate (-1..1) left to the arm."""
    font_px = max(10, round(height / 30))
    return font_px, min(_FILL, 1.0 - 2.0 * (font_px + 10) / height)


def _shot(arm: Arm, sim_result: SimResult, fps: float, width: int, height: int) -> _Shot:
    m = _load(sim_result)
    if sim_result.qpos.shape[1] != m.nq:
        raise DriverError(f"{sim_result.mjcf_path}: the run has {sim_result.qpos.shape[1]} "
                          f"positions, the model {m.nq}")
    m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), width)
    m.vis.global_.offheight = max(int(m.vis.global_.offheight), height)
    times = frame_times(sim_result, fps)
    n = sim_result.times_s.size
    idx = np.minimum(np.searchsorted(sim_result.times_s, times - 1e-9), n - 1)
    path_idx = np.unique(np.concatenate([np.arange(0, n, max(1, n // _MAX_SEGMENTS)), idx]))
    path = _ee_positions(m, arm.ee, sim_result.qpos[path_idx])
    # Every frame's pose is framed (up to _MAX_FRAMED_POSES), so no geom leaves the picture.
    framed = idx[np.unique(np.linspace(0, idx.size - 1, min(idx.size, _MAX_FRAMED_POSES)
                                       ).round().astype(int))]
    corners = _arm_geom_corners(m, sim_result.qpos[framed])
    cam = _camera(m, corners, path, width, height, top=_label_band(height)[1])
    return _Shot(m, idx, path_idx, path, cam)


def _iter_frames(arm: Arm, sim_result: SimResult, fps: float, width: int, height: int
                 ) -> Iterator[np.ndarray]:
    """The run's frames one at a time, ``(height, width, 3)`` uint8 RGB each (a 12 s run at
    25 fps and 640x480 is 290 MB of frames: the encoders take them as they come)."""
    shot = _shot(arm, sim_result, fps, width, height)
    width_px = max(2.0, width / 160)
    try:
        renderer = mujoco.Renderer(shot.model, height=height, width=width,
                                   max_geom=1000 + shot.path_m.shape[0])
    except Exception as e:  # the GL backends raise their own error types
        raise DriverError(f"offscreen rendering is not available ({type(e).__name__}: "
                          f"{str(e).splitlines()[0] if str(e) else ''}); set MUJOCO_GL=egl "
                          f"before starting") from None
    d = mujoco.MjData(shot.model)
    with renderer:
        for i in shot.frame_idx:
            d.qpos[:] = sim_result.qpos[i]
            mujoco.mj_forward(shot.model, d)
            renderer.update_scene(d, camera=shot.camera)
            _add_path(renderer.scene, shot.path_m, int(np.searchsorted(shot.path_idx, i)),
                      width_px)
            yield renderer.render().copy()


def render_frames(
    arm: Arm, sim_result: SimResult, *, fps: float = 25, width: int = VIDEO_SIZE_PX[0],
    height: int = VIDEO_SIZE_PX[1],
) -> list[np.ndarray]:
    """Offscreen RGB frames ``(height, width, 3)`` uint8 of the run at ``fps``, the camera
    framing the arm and its tool path (see :func:`_camera`).

    Args:
        arm: the arm (``ee`` names the end-effector site or body whose path is drawn).
        sim_result: :func:`drivers.sim.simulate`'s result.
        fps: frames per second; one frame every ``1/fps`` s of the run.
        width, height: pixels.
    Returns:
        ``floor(duration·fps) + 1`` frames, each ``(height, width, 3)`` uint8 RGB.
    """
    return list(_iter_frames(arm, sim_result, fps, width, height))


def _labelled(frame: np.ndarray, text: str, font: ImageFont.FreeTypeFont | ImageFont.ImageFont
              ) -> Image.Image:
    """The frame with ``text`` at its top left, dark on a light box (legible on sky or floor)."""
    im = Image.fromarray(frame)
    draw = ImageDraw.Draw(im, "RGBA")
    x0, y0, x1, y1 = draw.textbbox((8, 6), text, font=font)
    draw.rectangle((x0 - 4, y0 - 3, x1 + 4, y1 + 3), fill=(255, 255, 255, 170))
    draw.text((8, 6), text, fill=(15, 15, 25), font=font)
    return im


def _labelled_frames(arm: Arm, sim_result: SimResult, fps: float, width: int, height: int
                     ) -> Iterator[Image.Image]:
    font = ImageFont.load_default(size=_label_band(height)[0])
    times = frame_times(sim_result, fps)
    for frame, t in zip(_iter_frames(arm, sim_result, fps, width, height), times, strict=True):
        yield _labelled(frame, f"{arm.name}   t = {t:5.2f} s", font)


def render_gif(
    arm: Arm, sim_result: SimResult, path: str | Path, *, fps: float = 25,
    width: int = GIF_SIZE_PX[0], height: int = GIF_SIZE_PX[1],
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
    images = [im.convert("P", palette=Image.Palette.ADAPTIVE, colors=128)
              for im in _labelled_frames(arm, sim_result, fps, width, height)]
    p = Path(path)
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        images[0].save(p, save_all=True, append_images=images[1:],
                       duration=round(1000 / fps), loop=0, optimize=False)
    except OSError as e:
        raise DriverError(f"{path}: cannot write the GIF: {e.strerror or e}") from None
    return p


def render_video(
    arm: Arm, sim_result: SimResult, path: str | Path, *, fps: float = 25,
    width: int = VIDEO_SIZE_PX[0], height: int = VIDEO_SIZE_PX[1], crf: int = _CRF,
) -> Path:
    """Render the run offscreen to an H.264 MP4 with the end-effector path drawn.

    The frames go straight to libx264 (yuv420p, x264's ``medium`` preset, constant rate factor
    ``crf``) as they are rendered; the file is written beside ``path`` and moved there when
    complete (a failed run leaves nothing), with its index at the front (``faststart``) so
    that a browser plays it while it loads.

    Args:
        arm: the arm (``ee`` names the end-effector site or body).
        sim_result: :func:`drivers.sim.simulate`'s result.
        path: the ``.mp4`` to write.
        fps: frames per second; one frame every ``1/fps`` s of the run.
        width, height: pixels, even, :data:`MIN_SIDE_PX` to :data:`MAX_SIDE_PX`.
        crf: x264's constant rate factor, 0 (lossless) to 51.
    Returns:
        the path written (``floor(duration·fps) + 1`` frames at ``fps``).
    """
    import av.error  # FFmpeg's libraries load in ~0.1 s: only when a video is asked for

    p = check_video_path(path)
    check_frame_size(width, height)
    if not 0 <= crf <= 51:
        raise DriverError(f"{path}: crf {crf} must lie in 0..51")
    part = p.with_name(p.name + ".part")
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        with av.open(str(part), "w", format="mp4", options={"movflags": "+faststart"}) as out:
            stream = out.add_stream("libx264", rate=Fraction(fps).limit_denominator(1001))
            stream.width, stream.height, stream.pix_fmt = width, height, "yuv420p"
            stream.options = {"crf": str(crf), "preset": "medium"}
            for im in _labelled_frames(arm, sim_result, fps, width, height):
                out.mux(stream.encode(av.VideoFrame.from_ndarray(np.asarray(im), format="rgb24")))
            out.mux(stream.encode(None))  # flush the encoder's delayed frames
        os.replace(part, p)
    except (av.error.FFmpegError, OSError) as e:
        part.unlink(missing_ok=True)
        raise DriverError(f"{path}: cannot write the video: "
                          f"{getattr(e, 'strerror', None) or e}") from None
    except BaseException:
        part.unlink(missing_ok=True)
        raise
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

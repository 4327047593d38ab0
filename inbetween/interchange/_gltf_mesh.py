"""Triangle meshes of an MJCF's visual geoms, built with numpy from MuJoCo's model data.

One :class:`TriangleMesh` per geom, in its body's frame (metres), with outward unit normals
and counter-clockwise triangles seen from outside (glTF's front face, spec §3.7.2.1).
Boxes, planes and meshes are flat-shaded; spheres, ellipsoids, capsules and cylinders are
smooth-shaded grids of rings (a ring that collapses to a point, at a pole or a cap's
centre, gives triangles instead of quads).

A geom is visual when MuJoCo's viewer shows it by default: group 0, 1 or 2, and not fully
transparent.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from inbetween.planner.rotations import matrix_from_quat

__all__ = ["TriangleMesh", "body_meshes"]

#: Segments around a round geom, and rings per quarter turn of a sphere's meridian.
_AROUND, _QUARTER = 24, 6
#: MuJoCo's default geom colour: a geom with a material and this colour shows the material's.
_DEFAULT_RGBA = (0.5, 0.5, 0.5, 1.0)
_VISIBLE_GROUPS = 3


@dataclass(frozen=True, eq=False)
class TriangleMesh:
    """A triangle mesh of one geom.

    Attributes:
        name: the geom's name (``geom<i>`` when it has none).
        positions_m: vertex positions ``(n, 3)``, metres, in the body's frame.
        normals: unit vertex normals ``(n, 3)``, same frame.
        triangles: vertex indices ``(m, 3)``, counter-clockwise seen from outside.
        rgba: the colour, four numbers in [0, 1].
        double_sided: seen from both sides (a plane).
    """

    name: str
    positions_m: np.ndarray
    normals: np.ndarray
    triangles: np.ndarray
    rgba: tuple[float, float, float, float]
    double_sided: bool = False


def _grid(positions: np.ndarray, normals: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                              np.ndarray]:
    """Triangles over rings ``(r, c, 3)`` whose columns go round (the last repeats the first)
    and whose rings go from the top down; zero-area triangles (at collapsed rings) dropped."""
    r, c = positions.shape[:2]
    idx = np.arange(r * c).reshape(r, c)
    a, b = idx[:-1, :-1], idx[1:, :-1]  # this ring, next ring (down)
    a1, b1 = idx[:-1, 1:], idx[1:, 1:]  # one column round
    tris = np.concatenate([np.stack([a, b, a1], -1).reshape(-1, 3),
                           np.stack([b, b1, a1], -1).reshape(-1, 3)])
    p = positions.reshape(-1, 3)
    area = np.linalg.norm(np.cross(p[tris[:, 1]] - p[tris[:, 0]], p[tris[:, 2]] - p[tris[:, 0]]),
                          axis=1)
    keep = area > 1e-12 * max(float(np.abs(p).max()), 1e-9) ** 2
    return p, normals.reshape(-1, 3), tris[keep]


def _around() -> tuple[np.ndarray, np.ndarray]:
    phi = np.linspace(0.0, 2 * np.pi, _AROUND + 1)
    phi[-1] = 0.0  # the seam repeats the first column exactly
    return np.cos(phi), np.sin(phi)


def _rings(theta: np.ndarray, z_shift: np.ndarray, radii: np.ndarray):
    """Sphere-like rings at polar angles ``theta`` (from +z), scaled by ``radii (3,)`` and
    shifted along z; normals of the scaled sphere."""
    cos_p, sin_p = _around()
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    unit = np.stack([st * cos_p, st * sin_p, np.broadcast_to(ct, (len(theta), len(cos_p)))],
                    -1)
    pos = unit * radii
    pos[..., 2] += z_shift[:, None]
    normal = unit / radii
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    return _grid(pos, normal)


def _ellipsoid(radii: np.ndarray):
    theta = np.linspace(0.0, np.pi, 2 * _QUARTER + 1)
    return _rings(theta, np.zeros_like(theta), radii)


def _capsule(radius: float, half_m: float):
    top = np.linspace(0.0, np.pi / 2, _QUARTER + 1)
    theta = np.concatenate([top, top + np.pi / 2])  # the equator twice: the straight side
    shift = np.where(np.arange(theta.size) <= _QUARTER, half_m, -half_m)
    return _rings(theta, shift, np.full(3, radius))


def _cylinder(radius: float, half_m: float):
    cos_p, sin_p = _around()
    rim = np.stack([cos_p, sin_p, np.zeros_like(cos_p)], -1) * radius
    centre = np.zeros_like(rim)
    up, down = np.array([0, 0, half_m]), np.array([0, 0, -half_m])
    pos = np.stack([centre + up, rim + up, rim + up, rim + down, rim + down, centre + down])
    radial = rim / radius
    z = np.broadcast_to([0.0, 0.0, 1.0], rim.shape)
    normal = np.stack([z, z, radial, radial, -z, -z])
    return _grid(pos, normal)


def _faces(centres: np.ndarray, normals: np.ndarray, us: np.ndarray, vs: np.ndarray):
    """Flat quads: centre ± u ± v, counter-clockwise about the normal (u × v = normal)."""
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float)
    pos = (centres[:, None] + corners[None, :, :1] * us[:, None]
           + corners[None, :, 1:] * vs[:, None]).reshape(-1, 3)
    nrm = np.repeat(normals, 4, axis=0)
    base = 4 * np.arange(len(centres))[:, None]
    tris = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]])
    return pos, nrm, tris


def _box(half: np.ndarray):
    eye = np.eye(3)
    centres, normals, us, vs = [], [], [], []
    for axis in range(3):
        u_axis, v_axis = (axis + 1) % 3, (axis + 2) % 3  # e_u × e_v = e_axis
        for sign in (1.0, -1.0):
            n = sign * eye[axis]
            centres.append(n * half[axis])
            normals.append(n)
            us.append(eye[u_axis] * half[u_axis] * sign)  # flipping u keeps u × v = n
            vs.append(eye[v_axis] * half[v_axis])
    return _faces(*(np.array(x) for x in (centres, normals, us, vs)))


def _plane(half_x: float, half_y: float):
    return _faces(np.zeros((1, 3)), np.array([[0.0, 0, 1]]), np.array([[half_x, 0, 0]]),
                  np.array([[0, half_y, 0.0]]))


def _mesh(model: mujoco.MjModel, mesh_id: int):
    v0, nv = model.mesh_vertadr[mesh_id], model.mesh_vertnum[mesh_id]
    f0, nf = model.mesh_faceadr[mesh_id], model.mesh_facenum[mesh_id]
    verts = np.array(model.mesh_vert[v0:v0 + nv], dtype=float)
    faces = np.array(model.mesh_face[f0:f0 + nf], dtype=np.int64)
    tri = verts[faces]  # (nf, 3, 3): flat shading, three vertices of its own per face
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(normal, axis=1)
    keep = length > 0
    tri, normal = tri[keep], normal[keep] / length[keep, None]
    pos = tri.reshape(-1, 3)
    return pos, np.repeat(normal, 3, axis=0), np.arange(pos.shape[0]).reshape(-1, 3)


def _rgba(model: mujoco.MjModel, g: int) -> tuple[float, float, float, float]:
    rgba = tuple(float(x) for x in model.geom_rgba[g])
    mat = int(model.geom_matid[g])
    if mat >= 0 and np.allclose(rgba, _DEFAULT_RGBA):
        rgba = tuple(float(x) for x in model.mat_rgba[mat])
    return rgba  # type: ignore[return-value]


def _geom_shape(model: mujoco.MjModel, g: int):
    """``(positions, normals, triangles)`` in the geom's frame, or a reason it has none."""
    kind = mujoco.mjtGeom(int(model.geom_type[g]))
    size = np.array(model.geom_size[g], dtype=float)
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return _box(size)
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return _ellipsoid(np.full(3, size[0]))
    if kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        return _ellipsoid(size)
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return _capsule(size[0], size[1])
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return _cylinder(size[0], size[1])
    if kind == mujoco.mjtGeom.mjGEOM_MESH and model.geom_dataid[g] >= 0:
        return _mesh(model, int(model.geom_dataid[g]))
    if kind == mujoco.mjtGeom.mjGEOM_PLANE:
        if size[0] > 0 and size[1] > 0:
            return _plane(size[0], size[1])
        return "an infinite plane"
    return f"a {kind.name.removeprefix('mjGEOM_').lower()} geom"


def body_meshes(model: mujoco.MjModel, body: int) -> tuple[list[TriangleMesh], list[str]]:
    """The visual geoms of ``body`` as triangle meshes in the body's frame.

    Args:
        model: the compiled MuJoCo model.
        body: the body's id.

    Returns:
        ``(meshes, notes)``: one :class:`TriangleMesh` per visual geom, and one line per
        visual geom that has no triangle form here (height fields, infinite planes).
    """
    meshes, notes = [], []
    for g in np.flatnonzero(model.geom_bodyid == body):
        g = int(g)
        rgba = _rgba(model, g)
        if model.geom_group[g] >= _VISIBLE_GROUPS or rgba[3] <= 0:
            continue
        name = model.geom(g).name or f"geom{g}"
        shape = _geom_shape(model, g)
        if isinstance(shape, str):
            notes.append(f"geom {name}: {shape} has no triangle mesh; not exported")
            continue
        pos, nrm, tris = shape
        rot = matrix_from_quat(np.array(model.geom_quat[g], dtype=float))
        meshes.append(TriangleMesh(
            name=name, positions_m=pos @ rot.T + model.geom_pos[g], normals=nrm @ rot.T,
            triangles=np.asarray(tris, dtype=np.int64), rgba=rgba,
            double_sided=int(model.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_PLANE)))
    return meshes, notes

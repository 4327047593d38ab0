"""The visual geoms of a MuJoCo model and their colours: the one rule every view follows.

A geom is visual when MuJoCo's viewer shows it by default: group 0, 1 or 2, and not fully
transparent. Its colour is its own ``rgba``, or its material's where the geom keeps MuJoCo's
default colour (how MuJoCo itself draws it). The studio's 3D view, the glTF export and any
other picture of an arm read them here. :class:`ArmBodies` poses the bodies that carry them
by MuJoCo's kinematics, the joints a trajectory does not move held at home.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from inbetween.models.loader import home_qpos
from inbetween.planner.arm import Arm
from inbetween.planner.errors import PlannerError

__all__ = ["ArmBodies", "geom_rgba", "is_visual", "visual_geoms"]

#: Geom types drawn as primitives or triangle meshes (a height field or an SDF is not).
_DRAWN = ("box", "sphere", "capsule", "cylinder", "ellipsoid", "plane", "mesh")

#: MuJoCo's default geom colour: a geom with a material and this colour shows the material's.
_DEFAULT_RGBA = (0.5, 0.5, 0.5, 1.0)
#: Geom groups MuJoCo's viewer shows by default (0, 1, 2).
_VISIBLE_GROUPS = 3


def geom_rgba(model: mujoco.MjModel, g: int) -> tuple[float, float, float, float]:
    """Geom ``g``'s colour, red, green, blue, alpha in [0, 1]: its own, or its material's
    where it keeps MuJoCo's default."""
    rgba = model.geom_rgba[g]
    mat = int(model.geom_matid[g])
    if mat >= 0 and np.allclose(rgba, _DEFAULT_RGBA):
        rgba = model.mat_rgba[mat]
    r, gr, b, a = (float(x) for x in rgba)
    return r, gr, b, a


def is_visual(model: mujoco.MjModel, g: int) -> bool:
    """Geom ``g`` is shown by MuJoCo's viewer by default: group 0-2, not fully transparent."""
    return int(model.geom_group[g]) < _VISIBLE_GROUPS and geom_rgba(model, g)[3] > 0


def visual_geoms(model: mujoco.MjModel, body: int | None = None) -> list[int]:
    """The visual geoms' ids, ascending: of ``body`` (its id) or, with None, of the model."""
    ids = range(model.ngeom) if body is None else np.flatnonzero(model.geom_bodyid == body)
    return [int(g) for g in ids if is_visual(model, int(g))]


class ArmBodies:
    """An arm's MJCF for pictures: the bodies that carry visual geoms, posed by MuJoCo's
    ``mj_kinematics`` per sample, every joint the trajectory does not move held at the home
    pose (as the simulator holds them).

    Args:
        arm: the arm (its ``mjcf_path``, joint names and home pose, rad).

    Attributes:
        model: the compiled ``MjModel``.
        geoms: the visual geoms' ids.
        bodies: the ids of the bodies that carry them, ascending.
        body_names: their names (``body<id>`` for an unnamed one).
    """

    def __init__(self, arm: Arm) -> None:
        if arm.mjcf_path is None:
            raise PlannerError(f"arm {arm.name} has no MJCF to draw it from")
        self.model = m = mujoco.MjModel.from_xml_path(arm.mjcf_path)
        self.data = mujoco.MjData(m)
        home = home_qpos(m)
        adr = []
        for name, q in zip(arm.joint_names, arm.home, strict=True):
            j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
            adr.append(int(m.jnt_qposadr[j]))
            home[adr[-1]] = q
        self.home, self.adr = home, np.array(adr)
        self.geoms = visual_geoms(m)
        self.bodies = sorted({int(m.geom_bodyid[g]) for g in self.geoms})
        self.body_names = [m.body(b).name or f"body{b}" for b in self.bodies]

    def poses(self, q: np.ndarray) -> np.ndarray:
        """``(n, n_bodies, 7)`` world_from_body as x, y, z (m), qw, qx, qy, qz for joint
        angles ``q (n, n_joints)`` rad in the arm's order."""
        m, d = self.model, self.data
        n = q.shape[0]
        qpos = np.tile(self.home, (n, 1))
        qpos[:, self.adr] = q
        xpos, xquat = np.empty((n, m.nbody, 3)), np.empty((n, m.nbody, 4))
        qp, xp, xq, kinematics = d.qpos, d.xpos, d.xquat, mujoco.mj_kinematics  # views
        for i in range(n):
            qp[:] = qpos[i]
            kinematics(m, d)
            xpos[i] = xp
            xquat[i] = xq
        return np.concatenate([xpos[:, self.bodies], xquat[:, self.bodies]], axis=2)

    def geom_records(self) -> list[dict[str, Any]]:
        """Each drawable visual geom in its body's frame: ``body`` (name), ``name``, ``type``
        (``"box"`` …), ``size``, ``pos`` (m), ``quat_wxyz``, ``rgba``; a mesh also its
        ``vertices`` ``(nv, 3)`` m and ``faces`` ``(nf, 3)`` int64."""
        m = self.model
        out = []
        for g in self.geoms:
            kind = mujoco.mjtGeom(int(m.geom_type[g])).name.removeprefix("mjGEOM_").lower()
            if kind not in _DRAWN:
                continue
            b = int(m.geom_bodyid[g])
            item: dict[str, Any] = {
                "body": self.body_names[self.bodies.index(b)], "name": m.geom(g).name,
                "type": kind, "size": np.array(m.geom_size[g]), "pos": np.array(m.geom_pos[g]),
                "quat_wxyz": np.array(m.geom_quat[g]), "rgba": np.array(geom_rgba(m, g))}
            if kind == "mesh":
                mesh = int(m.geom_dataid[g])
                v0, nv = m.mesh_vertadr[mesh], m.mesh_vertnum[mesh]
                f0, nf = m.mesh_faceadr[mesh], m.mesh_facenum[mesh]
                item["vertices"] = np.array(m.mesh_vert[v0:v0 + nv])
                item["faces"] = np.asarray(m.mesh_face[f0:f0 + nf], dtype=np.int64)
            out.append(item)
        return out

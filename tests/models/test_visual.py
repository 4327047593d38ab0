"""models.visual: which geoms MuJoCo's viewer shows by default and in which colour, on a tiny
inline MJCF whose every geom states the case it covers."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from inbetween.models import load_arm
from inbetween.models.visual import ArmBodies, geom_rgba, is_visual, visual_geoms

MJCF = """
<mujoco>
  <asset><material name="red" rgba="1 0 0 1"/></asset>
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1"/>
    <body name="link">
      <geom name="own" type="box" size="0.1 0.1 0.1" rgba="0 1 0 1"/>
      <geom name="by_material" type="sphere" size="0.1" material="red"/>
      <geom name="own_over_material" type="sphere" size="0.1" material="red" rgba="0 0 1 0.5"/>
      <geom name="collision_only" type="capsule" size="0.05 0.1" group="3"/>
      <geom name="clear" type="box" size="0.1 0.1 0.1" rgba="1 1 1 0"/>
      <geom name="group2" type="cylinder" size="0.05 0.1" group="2"/>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(MJCF)


def _id(model: mujoco.MjModel, name: str) -> int:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)


def test_a_geom_keeping_the_default_colour_shows_its_material(model) -> None:
    assert geom_rgba(model, _id(model, "own")) == (0.0, 1.0, 0.0, 1.0)
    assert geom_rgba(model, _id(model, "by_material")) == (1.0, 0.0, 0.0, 1.0)
    assert geom_rgba(model, _id(model, "own_over_material")) == (0.0, 0.0, 1.0, 0.5)
    assert geom_rgba(model, _id(model, "floor")) == (0.5, 0.5, 0.5, 1.0)


def test_groups_three_and_up_and_clear_geoms_are_not_visual(model) -> None:
    names = {g: model.geom(g).name for g in range(model.ngeom)}
    assert [names[g] for g in visual_geoms(model)] == \
        ["floor", "own", "by_material", "own_over_material", "group2"]
    link = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "link")
    assert [names[g] for g in visual_geoms(model, link)] == \
        ["own", "by_material", "own_over_material", "group2"]
    assert not is_visual(model, _id(model, "collision_only"))
    assert not is_visual(model, _id(model, "clear"))


def test_arm_bodies_pose_the_drawn_bodies_by_the_joint_angles() -> None:
    """desk6's first joint (yaw about the world z axis through the origin) turns the bodies
    above it: each keeps its height and its distance from the axis, and some move; the
    quaternions stay unit."""
    arm = load_arm("desk6")
    bodies = ArmBodies(arm)
    q = np.zeros((2, len(arm.joint_names)))
    q[:, 1] = 0.8          # the shoulder leans the arm out of the yaw axis
    q[1, 0] = np.pi / 2
    poses = bodies.poses(q)
    assert poses.shape == (2, len(bodies.bodies), 7)
    np.testing.assert_allclose(np.linalg.norm(poses[..., 3:], axis=-1), 1.0, atol=1e-9)
    radius = np.linalg.norm(poses[:, :, :2], axis=-1)
    np.testing.assert_allclose(radius[0], radius[1], atol=1e-9)   # a turn about the z axis
    np.testing.assert_allclose(poses[0, :, 2], poses[1, :, 2], atol=1e-9)
    assert np.any(np.abs(poses[0, :, :2] - poses[1, :, :2]) > 1e-3)
    assert {g["body"] for g in bodies.geom_records()} <= set(bodies.body_names)

"""planner.ik._task: Task validation, one shared Task per kind, and every task's residual:
zero at the target, and its Jacobian against central differences of the residual."""

from __future__ import annotations

import numpy as np
import pytest
from ik_rig import DESK6, OMX4, random_q

from inbetween.planner.errors import PlannerError
from inbetween.planner.ik import KINDS, Task
from inbetween.planner.ik._lm import chain_info
from inbetween.planner.ik._task import UP, Targets, as_task, horizontal, residual_fn


def test_task_normalises_its_axis_and_refuses_bad_ones():
    assert Task("position+axis", (0.0, 3.0, 4.0)).tool_axis_ee == (0.0, 0.6, 0.8)
    np.testing.assert_array_equal(Task().axis, [0.0, 0.0, 1.0])
    with pytest.raises(PlannerError, match="IK task 'orientation' is not one of pose, position"):
        Task("orientation")
    for axis in [(0.0, 0.0, 0.0), (np.nan, 0.0, 1.0)]:
        with pytest.raises(PlannerError, match="is not a direction"):
            Task("position+axis", axis)


def test_as_task_shares_one_task_per_kind_and_passes_tasks_through():
    assert as_task("position") is as_task("position")
    assert as_task("position").kind == "position"
    mine = Task("position+axis", (1.0, 0.0, 0.0))
    assert as_task(mine) is mine
    with pytest.raises(PlannerError):
        as_task("nope")


def test_horizontal_drops_the_vertical_part_with_fallbacks():
    v = np.array([[3.0, 4.0, 7.0], [0.0, 0.0, 2.0], [0.0, 0.0, 1.0]])
    fallback = np.array([[1.0, 0.0, 0.0], [0.0, -2.0, 5.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(horizontal(v, fallback), [[0.6, 0.8, 0.0], [0.0, -1.0, 0.0],
                                                         [1.0, 0.0, 0.0]])


def _residual(arm, kind, q, pose, tool, wp=1.3, wr=0.4):
    tgt = Targets.of(pose, tool, chain_info(arm.chain).pivot)
    t, jac = arm.chain.fk_and_jacobian(q)
    return residual_fn(kind, wp, wr, tool)(tgt, t, jac)


@pytest.mark.parametrize("kind", KINDS)
def test_residual_is_zero_at_the_target_and_its_jacobian_matches_differences(kind):
    arm = DESK6 if kind == "pose" else OMX4
    tool = np.array([0.0, 0.0, 1.0]) if kind != "position+axis" else np.array([0.6, 0.0, 0.8])
    q = random_q(arm, 40, seed=30)
    pose = arm.chain.fk(q)
    e, _, perr, rerr = _residual(arm, kind, q, pose, tool)
    assert np.abs(e).max() < 1e-7 and perr.max() < 1e-12 and rerr.max() < 1e-7
    # J_e is the rate of the achieved values and e = target − achieved, so de/dq = −J_e,
    # column by column: exactly for the position and pitch rows, to first order in the
    # rotation error for the rotation-vector rows (the log map's own rate is dropped)
    exact = kind in ("position", "position+pitch")
    spread = 0.2 if exact else 1e-4
    q_off = np.clip(q + np.random.default_rng(31).normal(0, spread, q.shape), arm.lower, arm.upper)
    e0, j_e, _, _ = _residual(arm, kind, q_off, pose, tool)
    assert j_e.shape == (40, e0.shape[1], arm.n_joints)
    assert e0.shape[1] == {"pose": 6, "position": 3, "position+pitch": 4, "position+axis": 6}[kind]
    h = 1e-6
    for j in range(arm.n_joints):
        dq = np.zeros(arm.n_joints)
        dq[j] = h
        ep = _residual(arm, kind, q_off + dq, pose, tool)[0]
        em = _residual(arm, kind, q_off - dq, pose, tool)[0]
        np.testing.assert_allclose((ep - em) / (2 * h), -j_e[:, :, j], atol=2e-5 if exact else 2e-4)


def test_pitch_residual_is_the_wrapped_pitch_difference():
    q = random_q(OMX4, 30, seed=32)
    pose = OMX4.chain.fk(q)
    tool = np.array([0.0, 0.0, 1.0])
    tgt = Targets.of(pose, tool, chain_info(OMX4.chain).pivot)
    axis = pose[:, :3, :3] @ tool
    radial = tgt.radial
    np.testing.assert_allclose(tgt.pitch, np.arctan2(axis @ UP, np.sum(axis * radial, -1)))
    assert np.abs(radial @ UP).max() < 1e-12
    # the same arm a little turned in pitch: the residual's last row is that turn (weighted)
    q2 = q.copy()
    q2[:, -1] += 0.05  # the last pitch joint turns the tool in the vertical plane
    e, _, _, rerr = _residual(OMX4, "position+pitch", q2, pose, tool, wr=2.0)
    np.testing.assert_allclose(np.abs(e[:, 3]), 2.0 * 0.05, atol=1e-9)
    np.testing.assert_allclose(rerr, 0.05, atol=1e-9)


def test_the_residual_log_map_is_the_shared_one_at_every_angle():
    from inbetween.planner.ik._task import _rotvec
    from inbetween.planner.rotations import matrix_from_rotvec, rotvec_from_matrix

    rng = np.random.default_rng(7)
    axes = rng.normal(size=(300, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    # small angles, the whole range, and the near-π stretch the shared function takes over
    angles = np.concatenate([rng.uniform(0, 1e-5, 50), rng.uniform(0, np.pi, 200),
                             np.pi - rng.uniform(0, 1e-3, 49), [np.pi]])
    rot = matrix_from_rotvec(axes * angles[:, None])
    ours, shared = _rotvec(rot), rotvec_from_matrix(rot)
    near_pi = angles > np.pi - 1e-6  # ±axis·π are the same rotation
    np.testing.assert_allclose(ours[~near_pi], shared[~near_pi], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(ours, axis=1), np.linalg.norm(shared, axis=1),
                               atol=1e-12)

"""planner.ik._one: the scalar one-target path gives the batched path's answers, or steps aside."""

from __future__ import annotations

import gc
import weakref

import numpy as np
import pytest

from inbetween.models.loader import load_arm
from inbetween.planner import ik
from inbetween.planner.errors import PlannerError
from inbetween.planner.ik import _analytic as ik_analytic
from inbetween.planner.ik import _one as ik_one
from inbetween.planner.ik import _solve as ik_solve
from inbetween.planner.ik._lm import chain_info, mid_range

DESK6 = load_arm("desk6")
OMX4 = load_arm("omx4")
FAM6 = chain_info(DESK6.chain).family


def _targets(arm, n, seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(arm.lower, arm.upper, (n, arm.n_joints))
    return q, arm.chain.fk(q), rng


def _one_by_one(arm, targets, seeds, **kw):
    return [ik.solve(arm, targets[k], None if seeds is None else seeds[k], **kw)
            for k in range(len(targets))]


@pytest.mark.parametrize("seeding", ["warm", "cold", "random"])
def test_one_at_a_time_agrees_with_the_batched_path_on_500_targets(seeding):
    q, targets, rng = _targets(DESK6, 500, seed=11)
    seeds = {"warm": np.clip(q + rng.uniform(-0.1, 0.1, q.shape), DESK6.lower, DESK6.upper),
             "cold": None,
             "random": rng.uniform(DESK6.lower, DESK6.upper, q.shape)}[seeding]
    batch = ik.solve(DESK6, targets, seeds)  # (500, 4, 4): the batched path
    for k in range(len(targets)):
        fast = ik_one.solve_one(DESK6.chain, FAM6, targets[k],
                                None if seeds is None else seeds[k], DESK6.lower, DESK6.upper,
                                1e-5, 1e-5)
        assert fast is not None, k  # every one of these is solved by the scalar path
        q_fast, perr, rerr = fast
        np.testing.assert_allclose(q_fast, batch.q[k], rtol=0, atol=1e-9)
        assert abs(perr - batch.position_error_m[k]) < 1e-9
        assert abs(rerr - batch.rotation_error_rad[k]) < 1e-9
    singles = _one_by_one(DESK6, targets, seeds)
    np.testing.assert_allclose([r.q for r in singles], batch.q, rtol=0, atol=1e-9)
    for field in ("success", "reason", "analytic", "iterations"):
        assert [getattr(r, field).item() for r in singles] == getattr(batch, field).tolist()


def test_result_has_the_shapes_and_types_of_the_batched_result():
    _, targets, _ = _targets(DESK6, 3, seed=12)
    fast = ik.solve(DESK6, targets[0])
    slow = ik.solve(DESK6, targets[0], analytic=False)  # not the scalar path
    for field in ("q", "success", "position_error_m", "rotation_error_rad", "iterations",
                  "reason", "analytic"):
        a, b = getattr(fast, field), getattr(slow, field)
        assert a.shape == b.shape and a.dtype.kind == b.dtype.kind, field
    assert fast.success_rate == 1.0 and fast.reason == "converged" and fast.analytic


def test_branch_and_bound_picks_the_nearest_of_all_eight_branches_under_tight_limits():
    # limits that cut through the branches: the nearest branch is often outside them
    lower = DESK6.lower * 0.6
    upper = DESK6.upper * 0.6
    q, targets, rng = _targets(DESK6, 300, seed=13)
    seeds = rng.uniform(lower, upper, q.shape)
    q_br, ok = ik_analytic.branches(FAM6, targets, seeds, "pose", np.array([0.0, 0.0, 1.0]))
    want, found = ik_analytic.nearest_branch(q_br, ok, seeds, lower, upper)
    n_found = 0
    for k in range(len(targets)):
        fast = ik_one.solve_one(DESK6.chain, FAM6, targets[k], seeds[k], lower, upper, 1e-5,
                                1e-5)
        if fast is None:
            continue  # no branch inside, or the batched path's polish decides
        assert found[k]
        np.testing.assert_allclose(fast[0], want[k], rtol=0, atol=1e-9)
        n_found += 1
    assert n_found > 30


def test_unreachable_and_limited_targets_step_aside_to_the_batched_path():
    far = DESK6.chain.fk(mid_range(DESK6.lower, DESK6.upper))
    far[:3, 3] += [2.0, 0.0, 0.0]  # two metres beyond a desktop arm
    assert ik_one.solve_one(DESK6.chain, FAM6, far, None, DESK6.lower, DESK6.upper, 1e-5,
                            1e-5) is None
    one = ik.solve(DESK6, far)
    batch = ik.solve(DESK6, far[None])
    assert not one.success and one.reason == batch.reason[0] == "out_of_reach"
    np.testing.assert_allclose(one.q, batch.q[0], atol=1e-12)


def test_errors_at_the_boundary_are_the_batched_path_s():
    _, targets, _ = _targets(DESK6, 1, seed=14)
    bent = targets[0].copy()
    bent[0, 0] += 0.01  # not a rotation
    with pytest.raises(PlannerError, match="not a rigid transform"):
        ik.solve(DESK6, bent)
    nan = targets[0].copy()
    nan[1, 3] = np.nan
    with pytest.raises(PlannerError, match="is not finite"):
        ik.solve(DESK6, nan)
    seed = mid_range(DESK6.lower, DESK6.upper)
    seed[2] = DESK6.upper[2] + 0.5
    with pytest.raises(PlannerError, match="is above the upper limit"):
        ik.solve(DESK6, targets[0], seed)
    with pytest.raises(PlannerError, match=r"expected \(\.\.\., 6\)"):
        ik.solve(DESK6, targets[0], np.zeros(5))
    with pytest.raises(PlannerError, match="tol_position_m must be > 0"):
        ik.solve(DESK6, targets[0], tol_position_m=0.0)


def test_other_families_and_tasks_take_the_batched_path():
    _, t4, _ = _targets(OMX4, 40, seed=15)
    _, t6, _ = _targets(DESK6, 40, seed=16)
    for arm, targets, mask in ((OMX4, t4, "pose"), (OMX4, t4, "position"),
                               (DESK6, t6, "position")):
        if arm is OMX4:  # a yaw-pitch family: the scalar path declines it
            assert all(ik_solve._one(arm.chain, t, None, arm.lower, arm.upper, 1e-5, 1e-5) is None
                       for t in targets)
        batch = ik.solve(arm, targets, mask=mask)
        singles = _one_by_one(arm, targets, None, mask=mask)
        # restarts draw their random seeds per call, so compare where the first attempt did
        first = [k for k in range(len(targets)) if batch.iterations[k] <= 60
                 and singles[k].iterations <= 60]
        assert len(first) > 20
        np.testing.assert_allclose([singles[k].q for k in first], batch.q[first], atol=1e-12)
    assert ik_solve._one(DESK6.chain, t6[0], None, DESK6.lower, DESK6.upper, 1e-5, 1e-5) is not None


def test_the_geometry_cache_follows_the_chain_object():
    moved = DESK6.chain.with_base(np.array([[0.0, -1.0, 0.0, 0.3], [1.0, 0.0, 0.0, -0.2],
                                            [0.0, 0.0, 1.0, 0.1], [0.0, 0.0, 0.0, 1.0]]))
    q, _, _ = _targets(DESK6, 30, seed=17)
    targets = moved.fk(q)
    batch = ik.solve(moved, targets, lower=DESK6.lower, upper=DESK6.upper)
    singles = _one_by_one(moved, targets, None, lower=DESK6.lower, upper=DESK6.upper)
    assert all(r.success for r in singles)
    np.testing.assert_allclose([r.q for r in singles], batch.q, rtol=0, atol=1e-9)
    ref = weakref.ref(moved)
    del moved
    gc.collect()
    assert ref() is None  # the caches keep no chain alive


def test_the_scalar_rotation_helpers_are_the_batched_ones():
    rng = np.random.default_rng(14)
    for _ in range(50):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = float(rng.uniform(-7.0, 7.0))
        np.testing.assert_allclose(ik_one._rot(tuple(axis), angle),
                                   ik_analytic.rotation(axis, angle), rtol=0, atol=1e-15)
        p, q = rng.normal(size=3), rng.normal(size=3)
        assert abs(ik_one._sp1(tuple(axis), tuple(p), tuple(q))
                   - ik_analytic._sp1(axis, p, q)) < 1e-14

"""planner.ik._analytic: the families are recognised from geometry; every closed-form branch
reaches its target and the true configuration is among them."""

from __future__ import annotations

import numpy as np
from ik_rig import DESK6, OMX4, pose_error, random_q

from inbetween.planner.ik import _analytic as ik_analytic
from inbetween.planner.ik._lm import chain_info


def test_builtin_arms_are_recognised_from_their_geometry():
    fam6 = chain_info(DESK6.chain).family
    fam4 = chain_info(OMX4.chain).family
    assert fam6 is not None and fam6.kind == "spherical_wrist"
    assert fam4 is not None and (fam4.kind, fam4.n_pitch, fam4.roll) == ("yaw_pitch", 3, False)



def test_every_closed_form_branch_reaches_the_target():
    q = random_q(DESK6, 50, seed=1)
    targets = DESK6.chain.fk(q)
    fam = chain_info(DESK6.chain).family
    q_br, ok = ik_analytic.branches(fam, targets, q, "pose", np.array([0.0, 0.0, 1.0]))
    assert q_br.shape == (50, 8, 6) and ok.all()
    dp, dr = pose_error(DESK6.chain, q_br, targets[:, None])
    assert dp.max() < 1e-12 and dr.max() < 1e-7
    # the true configuration is one of the branches (up to whole turns)
    wrapped = np.angle(np.exp(1j * (q_br - q[:, None])))
    assert np.all(np.min(np.abs(wrapped).max(-1), -1) < 1e-7)


def test_rotation_is_rodrigues_against_scipy():
    from scipy.spatial.transform import Rotation

    axis = np.array([2.0, -1.0, 2.0]) / 3.0
    angles = np.linspace(-4.0, 4.0, 33).reshape(3, 11)
    expected = Rotation.from_rotvec(angles.reshape(-1, 1) * axis).as_matrix().reshape(3, 11, 3, 3)
    np.testing.assert_allclose(ik_analytic.rotation(axis, angles), expected, atol=1e-14)



def test_wrap_to_limits_moves_by_whole_turns_to_the_copy_nearest_the_reference():
    rng = np.random.default_rng(5)
    lower, upper = np.array([-np.pi, -2.0, -3.5]), np.array([np.pi, 2.5, 3.5])
    q = rng.uniform(-12.0, 12.0, (400, 3))
    ref = rng.uniform(lower, upper, (400, 3))
    wrapped, inside = ik_analytic.wrap_to_limits(q, ref, lower, upper)
    turns = (wrapped - q) / (2 * np.pi)
    np.testing.assert_allclose(turns, np.round(turns), atol=1e-12)
    within = (wrapped >= lower - 1e-9) & (wrapped <= upper + 1e-9)
    assert np.array_equal(inside, within.all(-1))
    # within the limits, no other copy of the angle is both inside them and nearer the reference
    for shift in (-2 * np.pi, 2 * np.pi):
        other = wrapped + shift
        nearer = np.abs(other - ref) < np.abs(wrapped - ref) - 1e-12
        assert not np.any(within & nearer & (other >= lower) & (other <= upper))
    # the scalar path's copy (planner.ik._one) is the same rule in floats, clipped
    from inbetween.planner.ik._one import _wrap

    for k in range(40):
        for j in range(3):
            x, ok = _wrap(q[k, j], ref[k, j], lower[j], upper[j])
            assert x == np.clip(wrapped[k, j], lower[j], upper[j]) and ok == within[k, j]


def test_the_fixed_axis_rodrigues_and_skew_are_the_shared_rotations():
    from inbetween.planner import rotations

    rng = np.random.default_rng(6)
    for axis in rotations.quat_normalize(rng.normal(size=(5, 3))):  # unit 3-vectors
        angles = np.concatenate([rng.uniform(-7.0, 7.0, 20), [0.0, 1e-6, -3e-5, np.pi]])
        np.testing.assert_allclose(ik_analytic.rotation(axis, angles),
                                   rotations.matrix_from_axis_angle(axis, angles), atol=2e-15)
        np.testing.assert_array_equal(ik_analytic._skew(axis), rotations._skew(axis))

"""Shared pieces of the IK tests: the built-in arms, random configurations, pose errors."""

from __future__ import annotations

import numpy as np

from inbetween.models.loader import load_arm

DESK6 = load_arm("desk6")
OMX4 = load_arm("omx4")


def random_q(arm, n, seed=0):
    """``(n, n_joints)`` rad, uniform within the arm's limits (seeded)."""
    return np.random.default_rng(seed).uniform(arm.lower, arm.upper, (n, arm.n_joints))


def pose_error(chain, q, targets):
    """Position (m) and rotation-angle (rad) errors of ``chain.fk(q)`` against ``targets``."""
    t = chain.fk(q)
    dp = np.linalg.norm(t[..., :3, 3] - targets[..., :3, 3], axis=-1)
    rel = np.swapaxes(t[..., :3, :3], -1, -2) @ targets[..., :3, :3]
    cos = np.clip((np.trace(rel, axis1=-2, axis2=-1) - 1) / 2, -1, 1)
    return dp, np.arccos(cos)


def within(arm, q):
    """Every angle of ``q`` inside the arm's limits."""
    return np.all(q >= arm.lower) and np.all(q <= arm.upper)

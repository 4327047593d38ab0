"""A sampled motion: times, joint positions, velocities and accelerations.

A :class:`Trajectory` is what every later stage consumes: the simulator plays it, the
streamer samples it at its send times, the timing checks scan it. Time is first:
``q`` is ``(n_samples, n_joints)``.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from inbetween.planner.arrays import frozen_array
from inbetween.planner.errors import PlannerError

__all__ = ["Sampler", "Trajectory", "sample_times"]

Sampler = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]
"""A motion that can be evaluated at any times: ``sample(t) -> (q, qd, qdd)`` with ``t``
``(n,)`` s and each output ``(n, n_joints)`` in rad, rad/s and rad/s² (a clip made continuous,
a scripted hand's sway)."""


def sample_times(duration_s: float, fps: float) -> np.ndarray:
    """Frame times ``0, 1/fps, …`` up to and including ``duration_s``, s, shape ``(n,)``."""
    n = int(math.floor(duration_s * fps + 1e-9))
    t = np.arange(n + 1) / fps
    if duration_s - t[-1] > 1e-9:
        t = np.append(t, duration_s)
    return t


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Joint motion sampled at increasing times.

    Attributes:
        t: sample times, s, shape ``(n,)``, strictly increasing.
        q: joint positions, rad, ``(n, n_joints)``.
        qd: joint velocities, rad/s, ``(n, n_joints)``.
        qdd: joint accelerations, rad/s², ``(n, n_joints)``.
        joint_names: the joints, in column order.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    joint_names: tuple[str, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "joint_names", tuple(self.joint_names))
        t = frozen_array(self.t).reshape(-1)
        n, m = t.shape[0], len(self.joint_names)
        if n == 0:
            raise PlannerError("a trajectory needs at least one sample")
        if n > 1 and not np.all(np.diff(t) > 0):
            i = int(np.flatnonzero(~(np.diff(t) > 0))[0]) + 1
            raise PlannerError(f"trajectory times must increase: sample {i} at t={t[i]:.6g} s")
        object.__setattr__(self, "t", t)
        for name in ("q", "qd", "qdd"):
            a = frozen_array(getattr(self, name))
            if a.shape != (n, m):
                raise PlannerError(f"trajectory {name} has shape {a.shape}, expected {(n, m)}")
            bad = np.argwhere(~np.isfinite(a))
            if bad.size:
                i, j = bad[0]
                raise PlannerError(
                    f"trajectory {name} is not finite at t={t[i]:.6g} s, "
                    f"joint {self.joint_names[j]}"
                )
            object.__setattr__(self, name, a)

    @classmethod
    def from_positions(
        cls, t: Sequence[float] | np.ndarray, q: np.ndarray, joint_names: Sequence[str]
    ) -> Trajectory:
        """A trajectory from positions alone; velocities and accelerations by finite differences."""
        t = np.asarray(t, dtype=float)
        q = np.asarray(q, dtype=float)
        if t.shape[0] < 3:
            qd = np.zeros_like(q)
            qdd = np.zeros_like(q)
        else:
            # Bad times are reported by the constructor, not as a numpy warning here.
            with np.errstate(divide="ignore", invalid="ignore"):
                qd = np.gradient(q, t, axis=0)
                qdd = np.gradient(qd, t, axis=0)
        return cls(t=t, q=q, qd=qd, qdd=qdd, joint_names=tuple(joint_names))

    @property
    def duration(self) -> float:
        """Seconds from the first sample to the last."""
        return float(self.t[-1] - self.t[0])

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    def at_time(self, t_s: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, velocities and accelerations at any time(s).

        Between samples, positions follow the cubic Hermite curve through the neighbouring
        samples and their velocities (so that a sample taken between frames still moves
        smoothly); velocities and accelerations are interpolated linearly. Before the first
        sample and after the last, the end pose is held with zero velocity.

        Args:
            t_s: a time or an array of times, s, shape ``(...)``.
        Returns:
            ``(q, qd, qdd)``, each ``(..., n_joints)``.
        """
        ts = np.asarray(t_s, dtype=float)
        flat = ts.reshape(-1)
        t = self.t
        if t.shape[0] == 1:
            q = np.broadcast_to(self.q[0], (flat.size, self.n_joints)).copy()
            z = np.zeros_like(q)
            return q.reshape(*ts.shape, -1), z.reshape(*ts.shape, -1), z.reshape(*ts.shape, -1)
        i = np.clip(np.searchsorted(t, flat, side="right") - 1, 0, t.shape[0] - 2)
        h = (t[i + 1] - t[i])[:, None]
        u = np.clip((flat - t[i]) / h[:, 0], 0.0, 1.0)[:, None]
        q0, q1 = self.q[i], self.q[i + 1]
        v0, v1 = self.qd[i], self.qd[i + 1]
        u2, u3 = u * u, u * u * u
        q = (
            (2 * u3 - 3 * u2 + 1) * q0
            + (u3 - 2 * u2 + u) * h * v0
            + (-2 * u3 + 3 * u2) * q1
            + (u3 - u2) * h * v1
        )
        qd = v0 + u * (v1 - v0)
        qdd = self.qdd[i] + u * (self.qdd[i + 1] - self.qdd[i])
        outside = (flat < t[0]) | (flat > t[-1])
        qd[outside] = 0.0
        qdd[outside] = 0.0
        shape = (*ts.shape, self.n_joints)
        return q.reshape(shape), qd.reshape(shape), qdd.reshape(shape)

    def at_speed(self, speed: float) -> Trajectory:
        """The same motion played ``speed`` times as fast (``0.5``: half speed, twice as long).

        Velocities scale with ``speed`` and accelerations with ``speed²``: a first run on a
        real arm at half speed needs a quarter of the torque for acceleration.
        """
        if not (np.isfinite(speed) and speed > 0):
            raise PlannerError(f"speed must be a positive number, got {speed!r}")
        return Trajectory(t=self.t[0] + (self.t - self.t[0]) / speed, q=self.q,
                          qd=self.qd * speed, qdd=self.qdd * speed * speed,
                          joint_names=self.joint_names)

    def then(
        self, other: Trajectory, *, tol_rad: float = 1e-3, tol_rad_s: float = 1e-2
    ) -> Trajectory:
        """This motion followed by ``other``, whose times are shifted to start where this ends.

        The join must be seamless: ``other`` starts at this motion's last pose with the same
        velocity (within ``tol_rad`` and ``tol_rad_s``); a jump is an error naming the joint.
        The default position tolerance is below one tick of an X-series servo (1.5 mrad), so
        poses that agree to the servo's resolution (a pose keyed by its tool position, say)
        join without a visible step.
        """
        if other.joint_names != self.joint_names:
            raise PlannerError(f"cannot join trajectories of different joints: "
                               f"{self.joint_names} and {other.joint_names}")
        for name, a, b, tol, unit in (("position", self.q[-1], other.q[0], tol_rad, "rad"),
                                      ("velocity", self.qd[-1], other.qd[0], tol_rad_s, "rad/s")):
            gap = np.abs(a - b)
            if gap.max() > tol:
                j = int(np.argmax(gap))
                raise PlannerError(
                    f"the next motion starts with a {name} jump of {gap[j]:.4g} {unit} on "
                    f"joint {self.joint_names[j]} at t={self.t[-1]:.3f} s (tolerance {tol:g})"
                )
        t = other.t[1:] - other.t[0] + self.t[-1]
        return Trajectory(
            t=np.concatenate([self.t, t]), q=np.vstack([self.q, other.q[1:]]),
            qd=np.vstack([self.qd, other.qd[1:]]), qdd=np.vstack([self.qdd, other.qdd[1:]]),
            joint_names=self.joint_names,
        )

    # -- files ---------------------------------------------------------------------------

    def save_csv(self, path: str | Path) -> None:
        """Write ``t,<joint names…>`` and one row of positions (radians) per sample."""
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["t", *self.joint_names])
            for ti, qi in zip(self.t, self.q):
                w.writerow([repr(float(ti)), *(repr(float(x)) for x in qi)])

    @classmethod
    def load_csv(cls, path: str | Path) -> Trajectory:
        """Read a CSV written by :meth:`save_csv` (velocities by finite differences)."""
        try:
            with open(path, newline="") as f:
                rows = list(csv.reader(f))
        except OSError as e:
            raise PlannerError(f"{path}: cannot read: {e.strerror}") from None
        if not rows or rows[0][:1] != ["t"]:
            raise PlannerError(f"{path}: the first line must be the header t,<joint names…>")
        names = rows[0][1:]
        try:
            data = np.array([[float(x) for x in r] for r in rows[1:] if r], dtype=float)
        except ValueError as e:
            raise PlannerError(f"{path}: {e}") from None
        if data.ndim != 2 or data.shape[1] != len(names) + 1:
            raise PlannerError(f"{path}: every row needs {len(names) + 1} numbers")
        return cls.from_positions(data[:, 0], data[:, 1:], names)

    def save_npz(self, path: str | Path) -> None:
        """Write every array and the joint names to a NumPy ``.npz`` file."""
        np.savez(
            path, t=self.t, q=self.q, qd=self.qd, qdd=self.qdd,
            joint_names=np.array(self.joint_names),
        )

    @classmethod
    def load_npz(cls, path: str | Path) -> Trajectory:
        """Read a file written by :meth:`save_npz`."""
        with np.load(path, allow_pickle=False) as z:
            return cls(
                t=z["t"], q=z["q"], qd=z["qd"], qdd=z["qdd"],
                joint_names=tuple(str(s) for s in z["joint_names"]),
            )

"""Pictures of a plan and of its simulation: matplotlib figures drawn without pyplot, so no
backend is chosen, no display is needed and no global state is touched.

Angles are drawn in degrees (a picture is a printed report); the data stay radians.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from inbetween.drivers.errors import DriverError
from inbetween.planner.arm import Arm
from inbetween.planner.trajectory import Trajectory

from ._checks import check_result
from ._types import SimConfig, SimResult

__all__ = ["plot_trajectory", "plot_validation"]

_PLAN = dict(color="#1f77b4", lw=1.6, label="planned")
_SIM = dict(color="#d62728", lw=1.1, label="simulated")
# matplotlib style keywords (its **kwargs take values of any type)
_LIMIT: dict[str, Any] = dict(color="0.35", lw=0.9, ls="--", label="limit")
_FILL: dict[str, Any] = dict(color="0.85", alpha=0.6, lw=0)
_DEG = np.degrees(1.0)  # degrees per radian: the scale of every angle axis


def _limits(ax: Axes, lo: float, hi: float, scale: float = 1.0, label: bool = True) -> None:
    """Dashed lines at finite limits; the region beyond them shaded."""
    y0, y1 = ax.get_ylim()
    first = True
    for v in (lo, hi):
        if np.isfinite(v):
            ax.axhline(v * scale, **{**_LIMIT, "label": "limit" if label and first else None})
            first = False
    span = y1 - y0
    if np.isfinite(hi) and hi * scale < y1 + span:
        ax.axhspan(hi * scale, max(y1, hi * scale) + 0.05 * span, **_FILL)
    if np.isfinite(lo) and lo * scale > y0 - span:
        ax.axhspan(min(y0, lo * scale) - 0.05 * span, lo * scale, **_FILL)
    # keep the view on the motion, with the limit in sight when it is near
    near_lo = lo * scale if np.isfinite(lo) and lo * scale > y0 - 0.5 * span else y0
    near_hi = hi * scale if np.isfinite(hi) and hi * scale < y1 + 0.5 * span else y1
    pad = 0.08 * max(near_hi - near_lo, 1e-9)
    ax.set_ylim(min(y0, near_lo) - pad, max(y1, near_hi) + pad)
    far = [v * scale for v in (lo, hi) if np.isfinite(v) and not near_lo <= v * scale <= near_hi]
    if far:
        ax.text(0.01, 0.04, "limits " + ", ".join(f"{v:.4g}" for v in far) + " (off the plot)",
                transform=ax.transAxes, fontsize=7, color="0.35")


def _save(fig: Figure, path: str | Path) -> Path:
    p = Path(path)
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(p, dpi=90)
    except OSError as e:
        raise DriverError(f"{path}: cannot write the plot: {e.strerror}") from None
    return p


def _arm_limits(arm: Arm, names: tuple[str, ...]) -> tuple[np.ndarray, ...]:
    idx = [arm.joint_names.index(n) if n in arm.joint_names else -1 for n in names]
    pick = lambda a, d: np.array([a[i] if i >= 0 else d for i in idx])  # noqa: E731
    return (pick(arm.lower, -np.inf), pick(arm.upper, np.inf), pick(arm.velocity_limit, np.inf))


def plot_trajectory(
    traj: Trajectory,
    arm: Arm,
    path: str | Path,
    keys: Mapping[str, tuple[np.ndarray, np.ndarray]] | None = None,
) -> Path:
    """Every joint's position and velocity against time, with the arm's limits; a PNG.

    Args:
        traj: the plan (``t`` s, ``q`` rad, ``qd`` rad/s).
        arm: gives the joints' position and velocity limits.
        path: the PNG to write.
        keys: optional ``joint name → (times_s (k,), values_rad (k,))``, drawn as dots.
    Returns:
        the path written.
    """
    names = traj.joint_names
    lower, upper, vlim = _arm_limits(arm, names)
    n = len(names)
    fig = Figure(figsize=(12, 1.9 * n + 0.8))
    axes = fig.subplots(n, 2, sharex=True, squeeze=False)
    for j, name in enumerate(names):
        ax_q, ax_v = axes[j]
        ax_q.plot(traj.t, np.degrees(traj.q[:, j]), **_PLAN)
        if keys and name in keys:
            kt, kq = (np.asarray(a, dtype=float) for a in keys[name])
            ax_q.plot(kt, np.degrees(kq), "o", color="#ff7f0e", ms=5, zorder=5, label="keys")
        _limits(ax_q, lower[j], upper[j], _DEG, label=j == 0)
        ax_q.set_ylabel(f"{name}\nangle [deg]")
        ax_v.plot(traj.t, np.degrees(traj.qd[:, j]), **_PLAN)
        _limits(ax_v, -vlim[j], vlim[j], _DEG, label=j == 0)
        ax_v.set_ylabel("velocity [deg/s]")
        for ax in (ax_q, ax_v):
            ax.grid(alpha=0.3)
    axes[0, 0].set_title("position")
    axes[0, 1].set_title("velocity")
    axes[0, 0].legend(loc="upper right", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(f"{arm.name}: planned trajectory, {traj.duration:.2f} s")
    fig.tight_layout()
    return _save(fig, path)


def plot_validation(
    arm: Arm,
    traj: Trajectory,
    sim_result: SimResult,
    path: str | Path,
    *,
    config: SimConfig | None = None,
) -> Path:
    """One PNG of a validation run: a row per joint, a column per quantity.

    Columns: angle (planned, simulated, limits), velocity (planned, simulated, limit),
    actuator effort (against the stall torque and the check's threshold) and tracking error
    (simulated − planned, against the tolerance).

    Args:
        arm: the arm (its name goes in the title).
        traj: the plan that was simulated.
        sim_result: :func:`drivers.sim.simulate`'s result.
        path: the PNG to write.
        config: the thresholds to draw (default ``SimConfig()``).
    Returns:
        the path written.
    """

    config = config or SimConfig()
    r = sim_result
    report = check_result(r, config, arm.name)
    failed = {c.joint for c in report.checks if not c.passed and c.joint}
    n = len(r.joint_names)
    fig = Figure(figsize=(17, 1.9 * n + 0.9))
    axes = fig.subplots(n, 4, sharex=True, squeeze=False)
    t = r.times_s
    tol_deg = np.degrees(config.tracking_tolerance_rad)
    err_all_deg = np.degrees(r.tracking_error)  # (n, n_joints) simulated − planned
    for j, name in enumerate(r.joint_names):
        ax_q, ax_v, ax_e, ax_t = axes[j]
        first = j == 0
        k = traj.joint_names.index(name)
        ax_q.plot(traj.t, np.degrees(traj.q[:, k]), **_PLAN)
        ax_q.plot(t, np.degrees(r.q[:, j]), **_SIM)
        _limits(ax_q, r.lower[j], r.upper[j], _DEG, label=first)
        ax_q.set_ylabel(f"{name}{'  ✗' if name in failed else ''}\nangle [deg]",
                        color="#b00000" if name in failed else "black")
        ax_v.plot(traj.t, np.degrees(traj.qd[:, k]), **_PLAN)
        ax_v.plot(t, np.degrees(r.qd[:, j]), **_SIM)
        vl = config.velocity_fraction * r.velocity_limit[j]
        _limits(ax_v, -vl, vl, _DEG, label=first)
        ax_v.set_ylabel("velocity [deg/s]")
        ax_e.plot(t, r.effort_nm[:, j], **{**_SIM, "label": "actuator effort"})
        stall = r.effort_limit[j]
        if np.isfinite(stall):
            thr = config.effort_fraction * stall
            ax_e.axhline(thr, color="#ff7f0e", lw=0.9, ls=":",
                         label=f"{config.effort_fraction:.0%} of stall" if first else None)
            ax_e.axhline(-thr, color="#ff7f0e", lw=0.9, ls=":")
        _limits(ax_e, -stall, stall, label=False)
        if first and np.isfinite(stall):
            ax_e.plot([], [], **{**_LIMIT, "label": "stall torque"})
        ax_e.set_ylabel("effort [N·m]")
        ax_t.plot(t, err_all_deg[:, j], color="#9467bd", lw=1.1, label="simulated − planned")
        err_deg = np.abs(err_all_deg[:, j]).max()
        top = 1.15 * max(tol_deg, err_deg)  # the tolerance always in view: is it near?
        ax_t.set_ylim(-top, top)
        ax_t.axhline(tol_deg, **{**_LIMIT, "label": "tolerance" if first else None})
        ax_t.axhline(-tol_deg, **{**_LIMIT, "label": None})
        for lo, hi in ((tol_deg, top), (-top, -tol_deg)):
            if hi > lo:
                ax_t.axhspan(lo, hi, **_FILL)
        ax_t.set_ylabel("tracking error [deg]")
        for ax in axes[j]:
            ax.grid(alpha=0.3)
            if traj.t[-1] < t[-1]:
                ax.axvspan(traj.t[-1], t[-1], color="#e8f0ff", lw=0, zorder=0)
    for ax, title in zip(axes[0], ("angle", "velocity", "effort", "tracking error"),
                         strict=True):
        ax.set_title(title)
        ax.legend(loc="upper right", fontsize=7, framealpha=0.85)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    verdict = "ok" if report.ok else "FAILED: " + ", ".join(
        c.name for c in report.checks if not c.passed)
    fig.suptitle(f"{arm.name}: simulated validation — {verdict}"
                 f"  (blue band: holding the last pose)", fontsize=12)
    fig.tight_layout()
    return _save(fig, path)

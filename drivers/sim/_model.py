"""An arm's MJCF prepared for validation: joint and actuator map, the servo model, sensors.

The servo model (a Dynamixel in position mode, fed a densely streamed goal):

* **Position loop, output limited to the stall torque.** The servo's PID drives the motor's
  PWM, ``u = clamp(kp·e / τ_stall)``; the actuator's ``forcerange`` (or the arm's
  ``effort_limit`` when the model has none) is ``τ_stall``.
* **The torque-speed line outside that limit.** A DC motor gives
  ``τ = τ_stall·(u − ω/ω_no_load)``: back-EMF is damping that acts *after* the PWM limit. A
  MuJoCo ``position`` actuator instead clamps ``kp·e − kv·q̇`` as a whole, so a saturated
  servo would keep its full stall torque at any speed. The built-in models set
  ``kv = τ_stall/ω_no_load`` (the back-EMF damping); the sim copy moves that ``kv`` out of the
  actuator into the joint's damping, so at saturation the torque falls along the servo's line
  and the speed stays below ``ω_no_load`` without any clamp. (An actuator with ``kv = 0`` on a
  joint with finite stall torque and no-load speed gets damping ``τ_stall/ω_no_load``.)
* **Velocity feed-forward.** Left alone, that damping makes the loop lag a moving goal by
  ``(kv/kp)·q̇`` (MuJoCo's PD lag). A Dynamixel fed a dense trajectory with its velocity
  feed-forward gain set compensates it; the fraction compensated is
  ``SimConfig.velocity_feedforward`` (1.0: fully; 0.0: a servo with feed-forward off, which
  really does lag). Controls are ``ctrl = q_goal + ff·q̇_goal`` with
  ``ff = velocity_feedforward·d/kp`` per joint.

The sim copy also lifts ``ctrlrange`` of the mapped actuators so that the feed-forward offset
is not clipped; goals beyond the joint range show up in the joint-limit check instead.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from inbetween.drivers.errors import DriverError
from inbetween.planner.arm import Arm

__all__ = ["Perturbation", "SimModel", "geom_label"]

_FOUND_AND_DIST = 1 | 8  # contact sensor data bits: found, dist
_REDUCE_MINDIST = 1
_ONE_DOF = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))


@dataclass(frozen=True)
class Perturbation:
    """A perturbed copy of the model for robustness runs (all factors multiply the model's).

    Attributes:
        mass_scale: every body's mass and inertia.
        friction_scale: contact friction of every geom and the joints' dry friction.
        gain_scale: the servos' position gain kp (the motor's back-EMF damping is physics and
            stays).
    """

    mass_scale: float = 1.0
    friction_scale: float = 1.0
    gain_scale: float = 1.0

    def __post_init__(self) -> None:
        for name in ("mass_scale", "friction_scale", "gain_scale"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise DriverError(f"perturbation {name} must be a positive number, got {v!r}")


def geom_label(model: mujoco.MjModel, geom_id: int) -> str:
    """A geom's name, or ``body/geom<id>`` for an unnamed one."""
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, geom_id)
    if name:
        return name
    body = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.geom_bodyid[geom_id]))
    return f"{body or 'world'}/geom{geom_id}"


def _first_line(e: Exception) -> str:
    """The first line of MuJoCo's message (they run to several), else the error's type."""
    text = str(e).strip()
    return text.splitlines()[0] if text else type(e).__name__


def _load_spec(path: str | None, arm_name: str) -> mujoco.MjSpec:
    if path is None:
        raise DriverError(f"arm {arm_name} has no MJCF model file to simulate")
    if not Path(path).is_file():
        raise DriverError(f"{path}: model file not found")
    try:
        return mujoco.MjSpec.from_file(str(path))
    except (ValueError, RuntimeError) as e:
        raise DriverError(f"{path}: cannot load the MJCF model: {_first_line(e)}") from None


class SimModel:
    """An arm's MuJoCo model with its servos mapped to a trajectory's joints.

    Args:
        arm: the arm (its ``mjcf_path`` is loaded; its limits are the ones checked).
        joint_names: the joints to drive, in the trajectory's column order (default
            ``arm.joint_names``); each needs a ``<position>`` actuator with gear 1.
        velocity_feedforward: ``SimConfig.velocity_feedforward``, the share of the servo's
            velocity lag compensated (0.0 to 1.0).
        torque_speed_line: ``SimConfig.torque_speed_line``, move the back-EMF damping out of
            the force clamp.

    Attributes:
        model: the compiled ``MjModel`` (with an ``actuatorfrc`` sensor per mapped actuator
            and one contact sensor added).
        joint_names: the mapped joints, in the trajectory's column order.
        qpos_adr, dof_adr, act_id: ``(n_joints,)`` int arrays into qpos, qvel and ctrl.
        emf_damping: ``(n_joints,)`` N·m·s/rad, the back-EMF damping moved to the joints.
        effort_limit: ``(n_joints,)`` N·m, the stall torque the sim clamps at (``inf`` if none).
        lower, upper: ``(n_joints,)`` rad, the arm's position limits.
        velocity_limit: ``(n_joints,)`` rad/s.
        effort_adr: ``(n_joints,)`` sensordata indices of the actuator forces.
        contact_adr: sensordata index of the contact count (the distance follows it).
        ctrl0: ``(nu,)`` the hold controls of actuators the trajectory does not drive.
    """

    def __init__(
        self,
        arm: Arm,
        joint_names: Sequence[str] | None = None,
        *,
        velocity_feedforward: float = 1.0,
        torque_speed_line: bool = True,
    ) -> None:
        spec = _load_spec(arm.mjcf_path, arm.name)
        where = arm.mjcf_path
        names = tuple(arm.joint_names if joint_names is None else joint_names)
        probe = self._compile(spec, where)
        if probe.nu == 0:
            raise DriverError(f"{where}: the model has no actuators to drive its joints")
        for i, a in enumerate(spec.actuators):  # sensors refer to actuators by name
            if not a.name:
                a.name = f"_actuator{i}"
        joint_of_act = {}
        for a in range(probe.nu):
            if probe.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT:
                joint_of_act.setdefault(int(probe.actuator_trnid[a, 0]), a)
        jids, aids = [], []
        for name in names:
            j = mujoco.mj_name2id(probe, mujoco.mjtObj.mjOBJ_JOINT, name)
            if j < 0:
                raise DriverError(f"{where}: the model has no joint {name!r} (the trajectory's)")
            if probe.jnt_type[j] not in _ONE_DOF:
                raise DriverError(f"{where}: joint {name} is not a hinge or slide joint")
            if j not in joint_of_act:
                raise DriverError(f"{where}: joint {name} has no actuator")
            jids.append(j)
            aids.append(joint_of_act[j])
        for a in aids:
            spec.add_sensor(
                name=f"_effort_{spec.actuators[a].name}",
                type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
                objtype=mujoco.mjtObj.mjOBJ_ACTUATOR,
                objname=spec.actuators[a].name,
            )
        contact = spec.add_sensor(name="_contacts", type=mujoco.mjtSensor.mjSENS_CONTACT)
        contact.intprm[:3] = [_FOUND_AND_DIST, _REDUCE_MINDIST, 1]
        m = self._compile(spec, where)

        self.model = m
        self.mjcf_path = str(where)
        self.joint_names = names
        self.joint_id = np.array(jids, dtype=int)
        self.qpos_adr = m.jnt_qposadr[self.joint_id].astype(int)
        self.dof_adr = m.jnt_dofadr[self.joint_id].astype(int)
        self.act_id = np.array(aids, dtype=int)
        n = len(names)
        self.effort_adr = np.array(
            [m.sensor_adr[m.nsensor - 1 - n + i] for i in range(n)], dtype=int
        )
        self.contact_adr = int(m.sensor_adr[m.nsensor - 1])
        arm_index = [arm.joint_names.index(j) if j in arm.joint_names else -1 for j in names]
        self.lower = np.array([arm.lower[i] if i >= 0 else m.jnt_range[j, 0] if m.jnt_limited[j]
                               else -np.inf for i, j in zip(arm_index, jids, strict=True)])
        self.upper = np.array([arm.upper[i] if i >= 0 else m.jnt_range[j, 1] if m.jnt_limited[j]
                               else np.inf for i, j in zip(arm_index, jids, strict=True)])
        self.velocity_limit = np.array(
            [arm.velocity_limit[i] if i >= 0 else np.inf for i in arm_index]
        )
        arm_effort = np.array([arm.effort_limit[i] if i >= 0 else np.inf for i in arm_index])

        for k, a in enumerate(self.act_id):
            if m.actuator_gear[a, 0] != 1.0:
                raise DriverError(f"{where}: actuator of joint {names[k]} has gear "
                                  f"{m.actuator_gear[a, 0]:g}; only gear 1 is modelled")
            if (m.actuator_gaintype[a] != mujoco.mjtGain.mjGAIN_FIXED
                    or m.actuator_biastype[a] != mujoco.mjtBias.mjBIAS_AFFINE
                    or m.actuator_dyntype[a] != mujoco.mjtDyn.mjDYN_NONE
                    or not m.actuator_gainprm[a, 0] > 0
                    or not np.isclose(m.actuator_biasprm[a, 1], -m.actuator_gainprm[a, 0])):
                raise DriverError(f"{where}: actuator of joint {names[k]} is not a position "
                                  f"servo (a <position> actuator with kp > 0)")
            if not m.actuator_forcelimited[a] and math.isfinite(arm_effort[k]):
                m.actuator_forcelimited[a] = 1
                m.actuator_forcerange[a] = (-arm_effort[k], arm_effort[k])
            m.actuator_ctrllimited[a] = 0
        limited = m.actuator_forcelimited[self.act_id].astype(bool)
        self.effort_limit = np.where(
            limited, np.abs(m.actuator_forcerange[self.act_id]).min(axis=1), np.inf
        )
        kv = -m.actuator_biasprm[self.act_id, 2]
        line = np.isfinite(self.effort_limit) & np.isfinite(self.velocity_limit)
        fallback = np.where(line, self.effort_limit / np.where(line, self.velocity_limit, 1), 0)
        # d: the motor's back-EMF damping, N·m·s/rad; kept outside the force clamp
        self.emf_damping = np.where(kv > 0, kv, fallback) if torque_speed_line else np.zeros(n)
        # the velocity gain the feed-forward cancels: the moved damping, else the actuator's kv
        self._ff_gain = self.emf_damping if torque_speed_line else kv.copy()
        if torque_speed_line:
            m.actuator_biasprm[self.act_id, 2] = 0.0
            m.dof_damping[self.dof_adr] += self.emf_damping
        self.velocity_feedforward = float(velocity_feedforward)
        self.ctrl0 = np.zeros(m.nu)
        d = mujoco.MjData(m)
        for a in range(m.nu):  # undriven actuators hold the model's reference pose
            if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT:
                self.ctrl0[a] = d.qpos[m.jnt_qposadr[m.actuator_trnid[a, 0]]]
        self.static_geom = m.body_weldid[m.geom_bodyid] == 0

    @staticmethod
    def _compile(spec: mujoco.MjSpec, where: str | None) -> mujoco.MjModel:
        try:
            return spec.compile()
        except (ValueError, RuntimeError) as e:
            msg = f"{where}: cannot compile the MJCF model: {_first_line(e)}"
            raise DriverError(msg) from None

    # -- per-run models ------------------------------------------------------------------

    def ff_s(self, model: mujoco.MjModel | None = None) -> np.ndarray:
        """Velocity feed-forward per joint, s, for ``model`` (default: the unperturbed one)."""
        m = self.model if model is None else model
        kp = m.actuator_gainprm[self.act_id, 0]
        return self.velocity_feedforward * self._ff_gain / kp

    def perturbed(self, p: Perturbation) -> mujoco.MjModel:
        """A copy of :attr:`model` with masses, friction and servo gains scaled by ``p``."""
        m = self.model.__copy__()
        if p.mass_scale != 1.0:
            m.body_mass[1:] *= p.mass_scale
            m.body_inertia[1:] *= p.mass_scale
        if p.friction_scale != 1.0:
            m.geom_friction[:] *= p.friction_scale
            m.dof_frictionloss[:] *= p.friction_scale
        if p.gain_scale != 1.0:
            m.actuator_gainprm[self.act_id, 0] *= p.gain_scale
            m.actuator_biasprm[self.act_id, 1] *= p.gain_scale
        return m

    def initial_state(self, q0: np.ndarray, model: mujoco.MjModel | None = None) -> np.ndarray:
        """The full physics state at pose ``q0`` (rad, ``(n_joints,)``), at rest, time 0."""
        m = self.model if model is None else model
        d = mujoco.MjData(m)
        d.qpos[self.qpos_adr] = q0
        d.ctrl[:] = self.ctrl0
        d.ctrl[self.act_id] = q0
        mujoco.mj_forward(m, d)
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        state = np.empty(mujoco.mj_stateSize(m, spec))
        mujoco.mj_getState(m, d, state, spec)
        return state

    def controls(self, q_goal: np.ndarray, qd_goal: np.ndarray, ff_s: np.ndarray) -> np.ndarray:
        """Controls ``(n_steps, nu)`` from goals and goal velocities ``(n_steps, n_joints)``."""
        ctrl = np.empty((q_goal.shape[0], self.model.nu))
        ctrl[:] = self.ctrl0
        ctrl[:, self.act_id] = q_goal + ff_s * qd_goal
        return ctrl

    def name_contacts(
        self, qpos: np.ndarray, times_s: np.ndarray
    ) -> list[tuple[int, int, float, float]]:
        """Replay poses ``(k, nq)`` at ``times_s`` ``(k,)``: every ``(g1, g2, t, dist)`` contact."""
        m = self.model
        d = mujoco.MjData(m)
        out = []
        for row, t in zip(qpos, times_s, strict=True):
            d.qpos[:] = row
            mujoco.mj_fwdPosition(m, d)
            n = d.ncon
            if n == 0:
                continue
            c = d.contact  # the contact list's fields as arrays: no per-contact objects
            geom, dist, excl = c.geom[:n], c.dist[:n], c.exclude[:n]
            for (g1, g2), dd in zip(np.sort(geom, axis=1)[(excl == 0) & (dist <= 0)],
                                    dist[(excl == 0) & (dist <= 0)], strict=True):
                out.append((int(g1), int(g2), float(t), float(dd)))
        return out

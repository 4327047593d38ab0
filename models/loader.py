"""Turn an MJCF file into a ``planner.Arm`` with a ``planner.kinematics.Chain``.

``load_arm`` takes a built-in arm's name (``"desk6"``, ``"omx4"``) or the path of any MJCF
whose end effector hangs off a serial chain of hinge and slide joints. The chain runs from the
world to the end effector; joints off that path (free-floating objects, other branches) are
ignored.

Default end effector, when neither ``ee`` nor the hardware map names one: the body whose path
from the world carries the most hinge/slide joints (then the deepest, then the last in file
order) and has no free or ball joint on it; its last site if it has one, else the body itself.

Limits: ``lower``/``upper`` from ``range`` of limited joints; an unlimited hinge gets ``±π``
(one servo revolution, which is what a Dynamixel covers in position mode), an unlimited slide
``±inf``. ``effort_limit`` from the force range of the actuator on the joint (× its gear), else
from the joint's ``actuatorfrcrange``, else ``inf``. ``velocity_limit`` from the servos'
no-load speed (servos.toml) divided by the joint's gear ratio when a hardware map
``<stem>.toml`` sits beside the MJCF (every built-in arm has one), else ``inf``.
``acceleration_limit`` comes from the model's dynamics: the part of the stall torque left for
accelerating a joint (:data:`ACCELERATION_TORQUE_SHARE`, less gravity) over its largest
inertia, armature included (``inf`` without a force limit). ``home`` from the hardware map's
``home_deg``, else the MJCF keyframe named "home", else zeros.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np

from inbetween.models.hardware import ARMS_DIR, HardwareMap, load_hardware_map, load_servo_models
from inbetween.planner.arm import Arm
from inbetween.planner.errors import PlannerError
from inbetween.planner.kinematics import Chain, JointSpec, LinkSpec, transform

__all__ = ["builtin_arms", "chain_from_model", "load_arm", "resolve_mjcf"]

_KIND = {int(mujoco.mjtJoint.mjJNT_HINGE): "hinge", int(mujoco.mjtJoint.mjJNT_SLIDE): "slide",
         int(mujoco.mjtJoint.mjJNT_BALL): "ball", int(mujoco.mjtJoint.mjJNT_FREE): "free"}


def builtin_arms() -> tuple[str, ...]:
    """Names of the built-in arms (the MJCF files in ``models/``), sorted.

    Returns:
        the arms' names (``"desk6"``, ``"omx4"``), each a valid argument of :func:`load_arm`.
    """
    return tuple(sorted(p.stem for p in ARMS_DIR.glob("*.xml")))


def resolve_mjcf(name_or_path: str | Path) -> Path:
    """The MJCF path of a built-in arm's name, or the given path; an error if it is missing."""
    text = str(name_or_path)
    if text in builtin_arms():
        return ARMS_DIR / f"{text}.xml"
    path = Path(name_or_path)
    if not path.is_file():
        raise PlannerError(f"arm {text!r}: no such MJCF file and no built-in arm of that name "
                           f"(built-in: {', '.join(builtin_arms())})")
    return path


def _compile(path: Path) -> mujoco.MjModel:
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except Exception as exc:  # mujoco raises ValueError with a multi-line message
        message = " ".join(str(exc).split())
        raise PlannerError(f"{path}: MJCF does not compile: {message}") from None


def _body_path(m: mujoco.MjModel, body: int) -> list[int]:
    path = []
    while body != 0:
        path.append(body)
        body = int(m.body_parentid[body])
    return path[::-1]


def _body_joints(m: mujoco.MjModel, body: int) -> range:
    return range(m.body_jntadr[body], m.body_jntadr[body] + m.body_jntnum[body])


def _path_joints(m: mujoco.MjModel, body: int) -> list[int]:
    return [j for b in _body_path(m, body) for j in _body_joints(m, b)]


def _default_ee(m: mujoco.MjModel) -> tuple[str, int, int]:
    """(name, body id, site id or −1) of the default end effector."""
    best, best_key = -1, None
    for b in range(1, m.nbody):
        kinds = [int(m.jnt_type[j]) for j in _path_joints(m, b)]
        if any(_KIND[k] in ("free", "ball") for k in kinds):
            continue
        key = (len(kinds), len(_body_path(m, b)), b)
        if best_key is None or key > best_key:
            best, best_key = b, key
    if best < 0 or best_key is None or best_key[0] == 0:
        raise PlannerError("MJCF has no body on a chain of hinge/slide joints")
    sites = [s for s in range(m.nsite) if m.site_bodyid[s] == best]
    if sites:
        return m.site(sites[-1]).name or f"site{sites[-1]}", best, sites[-1]
    return m.body(best).name or f"body{best}", best, -1


def _find_ee(m: mujoco.MjModel, ee: str | None, path: Path) -> tuple[str, int, int]:
    if ee is None:
        return _default_ee(m)
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, ee)
    if site >= 0:
        return ee, int(m.site_bodyid[site]), site
    body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, ee)
    if body > 0:
        return ee, body, -1
    sites = [m.site(s).name for s in range(m.nsite) if m.site(s).name]
    raise PlannerError(f"{path}: no site or body named {ee!r} for the end effector "
                       f"(sites: {', '.join(sites) or 'none'})")


def chain_from_model(m: mujoco.MjModel, ee: str | None = None, source: str = "MJCF") -> Chain:
    """The chain from the world to end effector ``ee`` (a site or body name; default: see the
    module doc) of a compiled model. ``source`` names the model in error messages."""
    ee_name, ee_body, ee_site = _find_ee(m, ee, Path(source))
    links = []
    for b in _body_path(m, ee_body):
        joints = []
        for j in _body_joints(m, b):
            kind = _KIND[int(m.jnt_type[j])]
            name = m.joint(j).name or f"joint{j}"
            if kind not in ("hinge", "slide"):
                raise PlannerError(f"{source}: joint {name} on the chain to {ee_name} is a {kind} "
                                   f"joint; only hinge and slide joints are supported")
            joints.append(JointSpec(name=name, kind=kind, axis=tuple(m.jnt_axis[j]),
                                    anchor=tuple(m.jnt_pos[j]),
                                    ref=float(m.qpos0[m.jnt_qposadr[j]])))
        links.append(LinkSpec(name=m.body(b).name or f"body{b}", pos=tuple(m.body_pos[b]),
                              quat_wxyz=tuple(m.body_quat[b]), joints=tuple(joints)))
    if not any(link.joints for link in links):
        raise PlannerError(f"{source}: the chain to {ee_name} has no joints")
    body_from_ee = (transform(m.site_pos[ee_site], m.site_quat[ee_site]) if ee_site >= 0
                    else np.eye(4))
    return Chain.from_links(links, body_from_ee=body_from_ee, ee=ee_name)


def _effort_limits(m: mujoco.MjModel, joint_ids: list[int]) -> np.ndarray:
    out = np.full(len(joint_ids), math.inf)
    for k, j in enumerate(joint_ids):
        for a in range(m.nu):
            if (m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT and m.actuator_trnid[a, 0] == j
                    and m.actuator_forcelimited[a]):
                frc = float(np.max(np.abs(m.actuator_forcerange[a]))) * abs(m.actuator_gear[a, 0])
                out[k] = frc if math.isinf(out[k]) else out[k] + frc
        if math.isinf(out[k]) and m.jnt_actfrclimited[j]:
            out[k] = float(np.max(np.abs(m.jnt_actfrcrange[j])))
    return out


#: Share of a servo's stall torque that planned accelerations may claim; the rest is left for
#: gravity (counted separately), the torque the motor loses at speed, and the coupling
#: between joints that the diagonal inertia below leaves out.
ACCELERATION_TORQUE_SHARE = 0.5
_INERTIA_SAMPLES = 64


def _acceleration_limits(m: mujoco.MjModel, joint_ids: list[int], lower: np.ndarray,
                         upper: np.ndarray, effort: np.ndarray, home: np.ndarray) -> np.ndarray:
    """rad/s² per joint: what the actuator can give a joint on top of holding it up.

    ``(share·τ_stall − max gravity torque) / max inertia`` over the home pose and a seeded
    sample of poses within the limits, with the joint-space inertia (armature included) and
    gravity from MuJoCo. ``inf`` where the joint has no force limit.
    """
    out = np.full(len(joint_ids), math.inf)
    if not np.isfinite(effort).any():
        return out
    d = mujoco.MjData(m)
    dofs = np.array([m.jnt_dofadr[j] for j in joint_ids])
    qadr = np.array([m.jnt_qposadr[j] for j in joint_ids])
    lo = np.where(np.isfinite(lower), lower, -math.pi)
    hi = np.where(np.isfinite(upper), upper, math.pi)
    rng = np.random.default_rng(0)
    poses = np.vstack([home, rng.uniform(lo, hi, size=(_INERTIA_SAMPLES, len(joint_ids)))])
    inertia = np.zeros(len(joint_ids))
    gravity = np.zeros(len(joint_ids))
    full = np.zeros((m.nv, m.nv))
    for q in poses:
        d.qpos[:] = m.qpos0
        d.qpos[qadr] = q
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, full)
        inertia = np.maximum(inertia, np.diag(full)[dofs])
        gravity = np.maximum(gravity, np.abs(d.qfrc_bias[dofs]))
    spare = ACCELERATION_TORQUE_SHARE * effort - gravity
    ok = np.isfinite(effort) & (inertia > 0)
    out[ok] = np.maximum(spare[ok], 0.0) / inertia[ok]
    return out


def load_arm(name_or_path: str | Path, ee: str | None = None) -> Arm:
    """An :class:`~planner.arm.Arm` from a built-in arm's name or any serial-chain MJCF path.

    ``ee``: the end-effector site or body (default: the hardware map's ``ee``, else the module
    doc's rule). Errors (missing file, MJCF that does not compile, unknown ``ee``, no joints,
    a ball/free joint on the chain, a hardware map that disagrees with the MJCF) are one-line
    :class:`~planner.errors.PlannerError`.

    Args:
        name_or_path: a built-in arm's name (``"desk6"``) or the path of an MJCF file.
        ee: the end-effector site or body name; None for the default above.
    Returns:
        the arm: joint names in chain order, limits ``(n_joints,)`` (``lower``/``upper`` rad,
        ``velocity_limit`` rad/s, ``acceleration_limit`` rad/s², ``effort_limit`` N·m; m and
        N for a slide; ``inf`` where unknown), ``home`` ``(n_joints,)`` rad, and its chain.
    """
    path = resolve_mjcf(name_or_path)
    hw_path = path.with_suffix(".toml")
    hw: HardwareMap | None = load_hardware_map(hw_path) if hw_path.is_file() else None
    m = _compile(path)
    chain = chain_from_model(m, ee if ee is not None else (hw.ee if hw else None), str(path))
    ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in chain.joint_names]
    limited = np.array([bool(m.jnt_limited[j]) for j in ids])
    kinds = np.array(chain.joint_kinds)
    default = np.where(kinds == "hinge", math.pi, math.inf)
    ranges = np.array([m.jnt_range[j] for j in ids]).reshape(-1, 2)
    lower = np.where(limited, ranges[:, 0], -default)
    upper = np.where(limited, ranges[:, 1], default)

    velocity = np.full(chain.n_joints, math.inf)
    home = np.zeros(chain.n_joints)
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home")
    if key >= 0:
        home = np.array([m.key_qpos[key, m.jnt_qposadr[j]] for j in ids])
    if hw is not None:
        missing = [n for n in chain.joint_names if n not in hw.joint_names]
        if missing:
            raise PlannerError(f"{hw_path}: no servo for joint {missing[0]} of the chain to "
                               f"{chain.ee} (servos for {', '.join(hw.joint_names)})")
        servo_models = load_servo_models()
        for k, name in enumerate(chain.joint_names):
            servo = hw.by_joint(name)
            velocity[k] = servo_models[servo.model].no_load_speed_rad_s / servo.gear_ratio
        if hw.home_deg is not None:
            order = [hw.joint_names.index(n) for n in chain.joint_names]
            home = np.radians(np.array(hw.home_deg)[order])
    name = path.stem if path.parent.resolve() == ARMS_DIR else str(path)
    effort = _effort_limits(m, ids)
    return Arm(
        name=name, joint_names=chain.joint_names, lower=lower, upper=upper,
        velocity_limit=velocity,
        acceleration_limit=_acceleration_limits(m, ids, lower, upper, effort, home),
        effort_limit=effort,
        chain=chain, mjcf_path=str(path.resolve()), ee=chain.ee, home=home,
    )

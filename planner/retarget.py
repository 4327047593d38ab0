"""Retargeting: a clip made for one arm, re-bound to another.

**End-effector tracks** say where the tool goes, not how the joints turn, so they carry
over to any arm: the keys are re-solved by IK on the other arm. An optional workspace map
``p' = offset_m + scale · p`` moves the targets into the other arm's reach. Arms point their
tools along different axes of their end-effector frames (desk6 along +z, omx4 along +x);
given both axes, each key's orientation is turned so that the other arm's tool axis points
where the first arm's did. An arm with fewer joints gets a task it can do (``task``;
by default a full-pose clip becomes ``"position+pitch"`` on a 4- or 5-joint arm and
``"position"`` below). Every key is solved as :func:`planner.plan` will solve it (seeded
by the previous key's solution) and reported reachable or not, with the shortfall.

**Joint tracks** carry over through a joint-name map (``{"elbow_pitch": "elbow", …}``;
a joint mapped to ``""`` or ``None`` is dropped; unmapped joints keep their names). A key
outside the other arm's limits is an error naming the track, the key and the limit; it is
never clamped.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from inbetween.planner.arm import Arm
from inbetween.planner.clipfile import read_toml
from inbetween.planner.effector import effector_path, key_solutions
from inbetween.planner.errors import PlannerError, miss_text
from inbetween.planner.keyframes import Clip, EffectorKey, Track
from inbetween.planner.rotations import matrix_from_axis_angle, matrix_from_rpy, rpy_from_matrix

__all__ = ["KeyReach", "RetargetResult", "load_joint_map", "retarget"]


@dataclass(frozen=True)
class KeyReach:
    """One effector key on the other arm: its target (m, after the workspace map), whether
    IK reaches it, and by how much it falls short (m, rad: the task's own angle)."""

    index: int
    time_s: float
    target_m: tuple[float, float, float]
    reachable: bool
    position_error_m: float
    rotation_error_rad: float
    reason: str

    def message(self, source: str) -> str:
        x, y, z = self.target_m
        return (f"{source}: effector key {self.index} (t={self.time_s:g} s): target "
                f"({x:.3f}, {y:.3f}, {z:.3f}) m is not reachable "
                f"({self.reason.replace('_', ' ')}): "
                f"{miss_text(self.position_error_m, self.rotation_error_rad)} short")


@dataclass(frozen=True, eq=False)
class RetargetResult:
    """A clip re-bound to another arm.

    Attributes:
        clip: the clip for the other arm (its ``arm`` is the other arm's name).
        arm: the other arm's name.
        task: the IK task of the effector track on the other arm (None: no effector track).
        keys: per effector key, in order.
        joint_map: ``{source track: other arm's joint}`` of the joint tracks kept.
        dropped: source tracks left out (mapped to ``""``).
        notes: what was decided on the caller's behalf (a task chosen for fewer joints).
    """

    clip: Clip
    arm: str
    task: str | None
    keys: tuple[KeyReach, ...] = ()
    joint_map: dict[str, str] = field(default_factory=dict)
    dropped: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        """Every effector key is reachable on the other arm."""
        return all(k.reachable for k in self.keys)

    @property
    def unreachable(self) -> tuple[KeyReach, ...]:
        return tuple(k for k in self.keys if not k.reachable)

    def problems(self) -> list[str]:
        """One line per unreachable key."""
        return [k.message(self.clip.source) for k in self.unreachable]

    def to_dict(self) -> dict[str, Any]:
        return {"ok": self.ok, "arm": self.arm, "task": self.task,
                "keys": [vars(k) for k in self.keys], "joint_map": dict(self.joint_map),
                "dropped": list(self.dropped), "notes": list(self.notes),
                "problems": self.problems()}


def load_joint_map(path: str | Path) -> dict[str, str | None]:
    """A joint-name map from TOML: ``[joints]`` with ``source_joint = "other_joint"`` lines
    (``""`` drops the track)."""
    path = Path(path)
    doc = read_toml(path, "joint map")
    joints = doc.get("joints")
    if not isinstance(joints, dict) or set(doc) - {"joints"}:
        raise PlannerError(f"{path}: a joint map is one table [joints] of "
                           "source_joint = \"other_joint\" lines")
    for k, v in joints.items():
        if not isinstance(v, str):
            raise PlannerError(f"{path}: joints {k}: expected a joint name (or \"\"), got {v!r}")
    return {k: (v or None) for k, v in joints.items()}


def _map_tracks(clip: Clip, arm: Arm, joint_map: Mapping[str, str | None] | None
                ) -> tuple[tuple[Track, ...], dict[str, str], tuple[str, ...]]:
    mapping = dict(joint_map or {})
    unknown = sorted(set(mapping) - {t.joint for t in clip.tracks})
    if unknown:
        raise PlannerError(f"{clip.source}: joint map: the clip has no track {unknown[0]!r}")
    kept: list[Track] = []
    used: dict[str, str] = {}
    dropped: list[str] = []
    for track in clip.tracks:
        dst = mapping.get(track.joint, track.joint)
        if not dst:
            dropped.append(track.joint)
            continue
        where = f"{clip.source}: track {track.joint}" + (f" -> {dst}" if dst != track.joint else "")
        if dst not in arm.joint_names:
            raise PlannerError(
                f"{where}: arm {arm.name} has no joint {dst!r}; map it to one of "
                f"{', '.join(arm.joint_names)} or drop it (map it to \"\")")
        if dst in used.values():
            other = next(s for s, d in used.items() if d == dst)
            raise PlannerError(f"{where}: track {other} is mapped to {dst} too")
        j = arm.joint_names.index(dst)
        lo, hi = arm.lower[j], arm.upper[j]
        for i, k in enumerate(track.keys):
            if not lo <= k.value <= hi:
                raise PlannerError(
                    f"{where} key {i} (t={k.time_s:g} s): {math.degrees(k.value):.3f} deg is "
                    f"outside arm {arm.name}'s limits of {dst} [{math.degrees(lo):.3f}, "
                    f"{math.degrees(hi):.3f}] deg")
        used[track.joint] = dst
        kept.append(replace(track, joint=dst))
    return tuple(kept), used, tuple(dropped)


def _turn_to_axis(src_axis: Sequence[float], dst_axis: Sequence[float]) -> np.ndarray:
    """The smallest rotation ``R`` (3×3) with ``R @ dst_axis = src_axis``: the other arm's
    end-effector frame in the first one's, tool axis on tool axis."""
    a = np.asarray(dst_axis, dtype=float)
    b = np.asarray(src_axis, dtype=float)
    if a.shape != (3,) or b.shape != (3,) or min(np.linalg.norm(a), np.linalg.norm(b)) < 1e-9:
        raise PlannerError(f"retarget: tool axes {tuple(src_axis)}, {tuple(dst_axis)} must be "
                           "three-number directions")
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    axis = np.cross(a, b)
    s, c = float(np.linalg.norm(axis)), float(np.dot(a, b))
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        # Opposite axes: half a turn about any axis perpendicular to them.
        perp = np.cross(a, np.eye(3)[int(np.argmin(np.abs(a)))])
        return matrix_from_axis_angle(perp / np.linalg.norm(perp), np.pi)
    return matrix_from_axis_angle(axis / s, math.atan2(s, c))


def _default_task(clip_task: str, n_joints: int) -> str:
    if clip_task == "pose" and n_joints < 6:
        return "position+pitch" if n_joints >= 4 else "position"
    return clip_task


def retarget(
    clip: Clip,
    arm: Arm,
    *,
    joint_map: Mapping[str, str | None] | None = None,
    task: str | None = None,
    tool_axis_ee: Sequence[float] | None = None,
    source_tool_axis_ee: Sequence[float] = (0.0, 0.0, 1.0),
    offset_m: Sequence[float] = (0.0, 0.0, 0.0),
    scale: float = 1.0,
) -> RetargetResult:
    """Re-bind ``clip`` to ``arm``: joint tracks through ``joint_map``, effector keys re-solved.

    Args:
        clip: the clip (made for any arm).
        arm: the other arm (``models.load_arm``); needs a chain for an effector track.
        joint_map: ``{clip joint: arm joint}``; ``""``/None drops a track; unmapped tracks
            keep their joint names.
        task: the other arm's IK task (``"pose"``, ``"position+axis"``, ``"position+pitch"``,
            ``"position"``); default: the clip's, or what the arm can do (module doc).
        tool_axis_ee, source_tool_axis_ee: the tool's pointing axis in the other arm's and
            the clip arm's end-effector frames (unit-free 3-vectors). With ``tool_axis_ee``
            given, key orientations turn so the other arm's axis points as the first did.
        offset_m, scale: the workspace map of key positions, ``p' = offset_m + scale·p`` (m).

    Returns:
        a :class:`RetargetResult` (unreachable keys are reported, not raised).

    Raises:
        PlannerError: a track whose joint the arm lacks, two tracks on one joint, a joint key
            outside the new limits (one line: track, key, value, limit), bad options.
    """
    tracks, used, dropped = _map_tracks(clip, arm, joint_map)
    notes: list[str] = []
    source = f"{clip.source} (on {arm.name})"
    eff = clip.effector
    if eff is None:
        if task is not None or tool_axis_ee is not None:
            raise PlannerError(f"{clip.source}: retarget: task and tool axes need an effector "
                               "track; the clip has none")
        new = replace(clip, arm=arm.name, tracks=tracks, source=source)
        return RetargetResult(new, arm.name, None, (), used, dropped)
    if arm.chain is None:
        raise PlannerError(f"{clip.source}: effector: arm {arm.name} has no kinematic chain")
    if not (math.isfinite(scale) and scale > 0):
        raise PlannerError(f"retarget: scale must be a positive number, got {scale!r}")
    offset = np.asarray(offset_m, dtype=float).reshape(-1)
    if offset.shape != (3,) or not np.all(np.isfinite(offset)):
        raise PlannerError(f"retarget: offset_m must be three finite numbers, got {offset_m!r}")
    n = int(arm.chain.n_joints)
    chosen = task or _default_task(eff.task, n)
    if chosen != eff.task and task is None:
        notes.append(f"arm {arm.name} has {n} joints: effector task {eff.task!r} became "
                     f"{chosen!r}")
    turn = np.eye(3) if tool_axis_ee is None else _turn_to_axis(source_tool_axis_ee, tool_axis_ee)
    keys = []
    for k in eff.keys:
        pos = offset + scale * np.asarray(k.position_m, dtype=float)
        rpy = k.rpy
        if rpy is not None and tool_axis_ee is not None:
            roll, pitch, yaw = rpy_from_matrix(matrix_from_rpy(np.array(rpy)) @ turn).tolist()
            rpy = (float(roll), float(pitch), float(yaw))
        keys.append(EffectorKey(k.time_s, (float(pos[0]), float(pos[1]), float(pos[2])), rpy,
                                k.mode, k.ease))
    new_eff = replace(eff, keys=tuple(keys), task=chosen)
    new = replace(clip, arm=arm.name, tracks=tracks, effector=new_eff, source=source)
    reach = _reach(new, arm, chosen)
    return RetargetResult(new, arm.name, chosen, reach, used, dropped, tuple(notes))


def _reach(clip: Clip, arm: Arm, task: str) -> tuple[KeyReach, ...]:
    """IK at every effector key, seeded as :func:`planner.effector.effector_channels` seeds."""
    path = effector_path(clip)
    out = []
    for i, target, r in key_solutions(arm, path, task if path.oriented else "position"):
        x, y, z = (float(v) for v in target[:3, 3])
        out.append(KeyReach(i, path.track.keys[i].time_s, (x, y, z), bool(r.success),
                            float(r.position_error_m), float(r.rotation_error_rad), str(r.reason)))
    return tuple(out)

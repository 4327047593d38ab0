"""BVH files read: the skeleton (joints, offsets, channels) and the motion, as the file wrote it.

A BVH (Biovision Hierarchy) file has two parts. ``HIERARCHY`` is a tree of joints, each with
an ``OFFSET`` from its parent (the file's length units, often centimetres), a ``CHANNELS``
line naming what the motion animates and in which order (``Xposition Yposition Zposition``,
``Zrotation Xrotation Yrotation`` …), and ``End Site`` leaves. ``MOTION`` says
``Frames: N`` and ``Frame Time: dt`` (seconds), then one line per frame with every channel's
value in the order the hierarchy declared them; rotations are degrees.

A joint's rotation is the product of its rotation channels in the order of its CHANNELS line,
``R = R_c1(a1) · R_c2(a2) · R_c3(a3)`` (intrinsic: ``Zrotation Xrotation Yrotation`` turns
about z, then about the new x, then about the newer y), and its place in the parent is its
OFFSET, each position channel replacing that coordinate (a root's position channels are
where it is, as Blender and most readers take them). So
``parent_from_joint = Trans(offset or position) · R`` and ``world_from_joint`` is the product
down the tree (:meth:`BvhTake.world_from_joint`).

Our own reader rather than ``bvhio``: bvhio turns every joint's channels into a quaternion at
once, so the Euler values the joint mapping maps are lost (a 200° channel comes back as
−160°, and a turn unwrapped by the exporter jumps by 360°); it loops forever on a file with
fewer frame lines than ``Frames:`` says, takes ``nan`` silently (spreading it over the whole
rotation, so which channel was bad is gone), and pins exact versions of PyGLM and
spatial-transform. The format is small; this reader keeps every value as written and says
where a file is wrong: the file, the line, the joint, the channel, the frame and its time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from inbetween.planner import PlannerError
from inbetween.planner.arrays import frozen_array

from ._files import read_limited

__all__ = ["CHANNELS", "MAX_BVH_FILE_BYTES", "MAX_BVH_HIERARCHY_CHARS",
           "MAX_BVH_JOINTS", "MAX_BVH_VALUES", "BvhJoint",
           "BvhTake", "read_bvh", "rotation_about"]

#: The channel names of the format, in their canonical spelling (files vary in case).
CHANNELS = ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")
_CANONICAL = {c.lower(): c for c in CHANNELS}

#: Values no capture produces: past them a number is a corrupt file, not a motion. Rotations
#: may exceed a turn (exporters unwrap), not by a hundred turns.
ABSURD_DEG = 36000.0
ABSURD_UNITS = 1e7
#: The largest BVH file read (bytes): a 5-minute take of 60 joints at 120 Hz is about 60 MB.
MAX_BVH_FILE_BYTES = 128 * 2**20
#: The most joints in a hierarchy (a full body with fingers and a face is a few hundred).
MAX_BVH_JOINTS = 10_000
#: The longest HIERARCHY section (characters; its words are held with their lines while it
#: is read): 10 000 joints of 200 characters each are 2 M.
MAX_BVH_HIERARCHY_CHARS = 8 * 2**20
#: The most values (frames × channels) in a take: 128 MB as float64.
MAX_BVH_VALUES = 2**24


@dataclass(frozen=True)
class BvhJoint:
    """One joint of a BVH skeleton.

    Attributes:
        name: the joint's name as the file spells it.
        parent: the index of its parent joint, -1 for the root.
        offset: ``(x, y, z)`` from the parent, in the file's length units.
        channels: its channels in the file's order (canonical spelling, ``CHANNELS``).
        first_column: the column of its first channel in :attr:`BvhTake.values`.
        end_site: the offset of its ``End Site`` (file units), or ``None``.
    """

    name: str
    parent: int
    offset: tuple[float, float, float]
    channels: tuple[str, ...]
    first_column: int
    end_site: tuple[float, float, float] | None = None

    def column(self, channel: str) -> int | None:
        """The column of ``channel`` in the motion, or ``None`` if the joint lacks it."""
        return self.first_column + self.channels.index(channel) if channel in self.channels \
            else None


@dataclass(frozen=True, eq=False)
class BvhTake:
    """A BVH file's skeleton and motion, the values as the file wrote them.

    Attributes:
        source: the file, for messages.
        joints: the joints in the file's order (a parent before its children).
        frame_time_s: seconds between frames.
        values: ``(n_frames, n_channels)``: every channel per frame, degrees for rotations,
            file units for positions.
    """

    source: str
    joints: tuple[BvhJoint, ...]
    frame_time_s: float
    values: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "values", frozen_array(self.values))

    @property
    def n_frames(self) -> int:
        """Frames in the motion."""
        return int(self.values.shape[0])

    @property
    def times_s(self) -> np.ndarray:
        """Frame times ``(n_frames,)``, s, from 0."""
        return np.arange(self.n_frames) * self.frame_time_s

    def index(self, name: str, where: str) -> int:
        """The index of joint ``name``; a one-line error naming ``where`` when it is not there."""
        for i, j in enumerate(self.joints):
            if j.name == name:
                return i
        raise PlannerError(f"{where}: {self.source} has no joint {name!r} (its joints: "
                           f"{', '.join(j.name for j in self.joints)})")

    def channel_values(self, joint: int, channel: str, where: str) -> np.ndarray:
        """One channel of one joint over the frames ``(n_frames,)`` (deg or file units)."""
        j = self.joints[joint]
        col = j.column(channel)
        if col is None:
            have = ", ".join(j.channels) or "none"
            raise PlannerError(f"{where}: {self.source} joint {j.name} has no channel "
                               f"{channel} (its channels: {have})")
        return self.values[:, col]

    def rest_length(self, joint: int) -> float:
        """The length of the bone from the parent to ``joint`` at rest, file units."""
        return float(np.linalg.norm(self.joints[joint].offset))

    def ancestors(self, joint: int) -> list[int]:
        """The chain from ``joint`` up to the root, ``joint`` first."""
        out = [joint]
        while self.joints[out[-1]].parent >= 0:
            out.append(self.joints[out[-1]].parent)
        return out

    def local_from_parent(self, joint: int) -> np.ndarray:
        """``parent_from_joint`` of one joint at every frame, ``(n_frames, 4, 4)``, file units:
        ``Trans(offset, position channels replacing coordinates) · R``, ``R`` the product of
        its rotation channels in the CHANNELS order."""
        j = self.joints[joint]
        local = np.broadcast_to(np.eye(4), (self.n_frames, 4, 4)).copy()
        local[:, :3, 3] = j.offset
        for k, channel in enumerate(j.channels):
            column = self.values[:, j.first_column + k]
            axis = "XYZ".index(channel[0])
            if channel.endswith("position"):
                local[:, axis, 3] = column
            else:
                local[:, :3, :3] = local[:, :3, :3] @ rotation_about(axis, np.radians(column))
        return local

    def world_from_joint(self) -> np.ndarray:
        """Every joint's frame at every frame: ``(n_frames, n_joints, 4, 4)``, file units
        (``n_frames × n_joints × 128`` bytes: for a few joints of a long take,
        :meth:`world_from_joints`)."""
        out = np.empty((self.n_frames, len(self.joints), 4, 4))
        for i, j in enumerate(self.joints):
            local = self.local_from_parent(i)
            out[:, i] = local if j.parent < 0 else out[:, j.parent] @ local
        return out

    def world_from_joints(self, joints: list[int]) -> np.ndarray:
        """The frames of the ``joints`` named (indices) at every frame: ``(n_frames,
        len(joints), 4, 4)``, file units; each the product down its own chain from the root,
        so the memory is that of the joints asked for, not of the whole skeleton."""
        out = np.empty((self.n_frames, len(joints), 4, 4))
        for k, joint in enumerate(joints):
            world = None
            for i in reversed(self.ancestors(joint)):
                local = self.local_from_parent(i)
                world = local if world is None else world @ local
            out[:, k] = world
        return out


def rotation_about(axis: int, angle_rad: np.ndarray) -> np.ndarray:
    """Rotations about the coordinate axis ``axis`` (0 x, 1 y, 2 z) by ``angle_rad (n,)``:
    ``(n, 3, 3)``, right-handed (counter-clockwise looking down the axis)."""
    a = np.asarray(angle_rad, dtype=float).reshape(-1)
    c, s = np.cos(a), np.sin(a)
    out = np.zeros((a.shape[0], 3, 3))
    i, k = [(1, 2), (2, 0), (0, 1)][axis]
    out[:, axis, axis] = 1.0
    out[:, i, i] = c
    out[:, k, k] = c
    out[:, i, k] = -s
    out[:, k, i] = s
    return out


class _Tokens:
    """The hierarchy's words with their line numbers, read one at a time."""

    def __init__(self, source: str, lines: list[str]) -> None:
        self.source = source
        self.words = [(w, n + 1) for n, line in enumerate(lines) for w in line.split()]
        self.at = 0

    def line(self) -> int:
        return self.words[min(self.at, len(self.words) - 1)][1] if self.words else 1

    def fail(self, message: str, line: int | None = None) -> PlannerError:
        return PlannerError(f"{self.source} line {line or self.line()}: {message}")

    def next(self, what: str) -> str:
        if self.at >= len(self.words):
            raise self.fail(f"the file ends where {what} should be")
        word = self.words[self.at][0]
        self.at += 1
        return word

    def expect(self, word: str) -> None:
        got = self.next(repr(word))
        if got != word:
            raise self.fail(f"expected {word!r}, found {got!r}", self.words[self.at - 1][1])

    def number(self, what: str) -> float:
        word = self.next(what)
        try:
            x = float(word)
        except ValueError:
            raise self.fail(f"{what}: {word!r} is not a number",
                            self.words[self.at - 1][1]) from None
        if not math.isfinite(x) or abs(x) > ABSURD_UNITS:
            raise self.fail(f"{what}: {word} is not a usable length", self.words[self.at - 1][1])
        return x


def _offset(tok: _Tokens, what: str) -> tuple[float, float, float]:
    tok.expect("OFFSET")
    return (tok.number(f"{what} OFFSET x"), tok.number(f"{what} OFFSET y"),
            tok.number(f"{what} OFFSET z"))


def _channels(tok: _Tokens, name: str) -> tuple[str, ...]:
    """A joint's CHANNELS line (after the word), canonical spelling, each checked."""
    line = tok.line()
    word = tok.next(f"joint {name} CHANNELS count")
    if not word.isdigit() or int(word) > 6:
        raise tok.fail(f"joint {name}: CHANNELS count {word[:20]!r} must be 0 to 6", line)
    names = [tok.next(f"joint {name} channel") for _ in range(int(word))]
    canonical = [_CANONICAL.get(c.lower()) for c in names]
    for c, known in zip(names, canonical, strict=True):
        if known is None:
            raise tok.fail(f"joint {name}: {c[:40]!r} is not a BVH channel (one of "
                           f"{', '.join(CHANNELS)})", line)
    if len(set(canonical)) != len(canonical):
        raise tok.fail(f"joint {name}: a channel is named twice in {' '.join(names)}", line)
    return tuple(c for c in canonical if c is not None)


def _hierarchy(tok: _Tokens) -> tuple[list[BvhJoint], int]:
    """The joints from the root's name to its closing ``}`` and the channel count.

    A loop over a stack of open joints rather than a recursion per level: a file's depth
    (2 000 nested joints, say) cannot exhaust Python's stack.
    """
    joints: list[BvhJoint] = []
    names: set[str] = set()
    open_joints: list[int] = []  # the joints whose block is being read, innermost last
    column = 0
    pending: tuple[str, int] | None = (tok.next("the root's name"), -1)
    while True:
        if pending is not None:  # a joint's name was read: its block opens
            name, parent = pending
            pending = None
            if len(joints) >= MAX_BVH_JOINTS:
                raise tok.fail(f"joint {name}: more than the limit of {MAX_BVH_JOINTS} joints")
            tok.expect("{")
            offset = _offset(tok, f"joint {name}")
            channels: tuple[str, ...] = ()
            if tok.at < len(tok.words) and tok.words[tok.at][0] == "CHANNELS":
                tok.next("CHANNELS")
                channels = _channels(tok, name)
            if name in names:
                raise tok.fail(f"two joints are named {name!r}")
            names.add(name)
            open_joints.append(len(joints))
            joints.append(BvhJoint(name, parent, offset, channels, column))
            column += len(channels)
            continue
        if not open_joints:
            return joints, column
        me = open_joints[-1]
        name = joints[me].name
        word = tok.next(f"a JOINT, an End Site or the '}}' closing joint {name}")
        if word == "}":
            open_joints.pop()
        elif word == "JOINT":
            pending = (tok.next("a joint name"), me)
        elif word == "End":
            tok.expect("Site")
            tok.expect("{")
            site = _offset(tok, f"joint {name} End Site")
            tok.expect("}")
            j = joints[me]
            joints[me] = BvhJoint(j.name, j.parent, j.offset, j.channels, j.first_column, site)
        else:
            raise tok.fail(f"joint {name}: expected JOINT, End Site or '}}', found "
                           f"{word[:40]!r}")


def _header_value(source: str, lines: list[str], at: int, label: str) -> tuple[str, int]:
    """``(the value after label, its line index)`` at the first non-blank line from ``at``
    (exporters leave blank lines between MOTION, Frames: and Frame Time:)."""
    while at < len(lines) and not lines[at].strip():
        at += 1
    if at >= len(lines) or not lines[at].strip().startswith(label):
        found = lines[at].strip()[:40] if at < len(lines) else "the end of the file"
        raise PlannerError(f"{source} line {at + 1}: expected '{label} …', found {found!r}")
    return lines[at].strip()[len(label):].strip(), at


def _text(source: str, data: bytes) -> str:
    """A BVH file's text: UTF-8 (a byte-order mark dropped), or Latin-1 when it is not UTF-8
    (older exporters write names such as ``Épaule`` in Latin-1; a name is kept as read)."""
    if b"\0" in data:
        raise PlannerError(f"{source}: not a BVH file (it is not text)")
    data = data[3:] if data[:3] == b"\xef\xbb\xbf" else data
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def read_bvh(path: str | Path) -> BvhTake:
    """Read a BVH file.

    Args:
        path: the ``.bvh`` file.

    Returns:
        A :class:`BvhTake`: the joints and the motion, ``values (n_frames, n_channels)`` as
        written (degrees, file units).

    Raises:
        PlannerError: not a BVH file, a syntax error (with its line), a frame line with the
            wrong number of values, fewer or more frame lines than ``Frames:`` says, a value
            that is not a number, not finite or absurd (file, line, frame, time, joint,
            channel and value).
    """
    path = Path(path)
    source = str(path)
    text = _text(source, read_limited(path, MAX_BVH_FILE_BYTES, source))
    lines = text.splitlines()
    first = text.split(maxsplit=1)[:1]
    if first != ["HIERARCHY"]:
        start = first[0][:20] if first else "nothing"
        raise PlannerError(f"{source}: not a BVH file (it starts with {start!r}, "
                           "not HIERARCHY)")
    motion_at = next((i for i, line in enumerate(lines) if line.strip() == "MOTION"), None)
    if motion_at is None:
        raise PlannerError(f"{source}: no MOTION section after the HIERARCHY")
    size = sum(len(line) for line in lines[:motion_at])
    if size > MAX_BVH_HIERARCHY_CHARS:
        raise PlannerError(f"{source}: a HIERARCHY of {size} characters, more than the limit of "
                           f"{MAX_BVH_HIERARCHY_CHARS}")
    tok = _Tokens(source, lines[:motion_at])
    tok.expect("HIERARCHY")
    tok.expect("ROOT")
    joints, n_channels = _hierarchy(tok)
    if tok.at < len(tok.words):
        word, line = tok.words[tok.at]
        raise tok.fail(f"after the root joint's '}}' expected MOTION, found {word[:40]!r}"
                       + (" (only one ROOT is read)" if word == "ROOT" else ""), line)
    frames_text, frames_at = _header_value(source, lines, motion_at + 1, "Frames:")
    time_text, time_at = _header_value(source, lines, frames_at + 1, "Frame Time:")
    if not frames_text.isdigit():
        raise PlannerError(f"{source} line {frames_at + 1}: Frames: {frames_text[:40]!r} is not "
                           "a count of frames")
    n_frames = int(frames_text)
    if n_frames < 1:
        raise PlannerError(f"{source} line {frames_at + 1}: Frames: {n_frames}: no motion")
    if n_frames * max(n_channels, 1) > MAX_BVH_VALUES:
        raise PlannerError(f"{source} line {frames_at + 1}: Frames: {n_frames} × {n_channels} "
                           f"channels is more than the limit of {MAX_BVH_VALUES} values")
    try:
        frame_time = float(time_text)
    except ValueError:
        frame_time = math.nan
    if not (math.isfinite(frame_time) and 0 < frame_time <= 10.0):
        raise PlannerError(f"{source} line {time_at + 1}: Frame Time: {time_text[:40]} s must "
                           "be a positive number of seconds (at most 10)")
    values = _motion(source, joints, lines, time_at + 1, n_frames, frame_time, n_channels)
    return BvhTake(source, tuple(joints), frame_time, values)


def _motion(source: str, joints: list[BvhJoint], lines: list[str], start: int, n_frames: int,
            frame_time: float, n_channels: int) -> np.ndarray:
    """The frame lines ``(n_frames, n_channels)``, each checked (one line per problem);
    read a line at a time into the array (the words of a whole take are never held)."""
    owner = [(j, c) for j in joints for c in j.channels]
    values = np.empty((n_frames, n_channels))
    line_of = np.empty(n_frames, dtype=np.int64)  # each frame's line (index), for messages
    f = 0
    for i in range(start, len(lines)):
        words = lines[i].split()
        if not words:
            continue
        if f == n_frames:
            extra = n_frames + sum(1 for line in lines[i:] if line.strip())
            raise PlannerError(f"{source} line {i + 1}: {extra} frame lines, but Frames: says "
                               f"{n_frames}")
        where = f"{source} line {i + 1} (frame {f}, t={f * frame_time:.3f} s)"
        if len(words) != n_channels:
            raise PlannerError(f"{where}: {len(words)} values, the skeleton has {n_channels} "
                               "channels")
        try:
            values[f] = [float(w) for w in words]
        except ValueError:
            k = next(k for k, w in enumerate(words) if not _is_number(w))
            j, c = owner[k]
            raise PlannerError(f"{where}: joint {j.name} {c}: {words[k][:40]!r} is not a "
                               "number") from None
        line_of[f] = i
        f += 1
    if f < n_frames:
        raise PlannerError(f"{source}: Frames: says {n_frames} frames, the file holds "
                           f"{f}: frame {f} (t={f * frame_time:.3f} s) and after are missing")
    bad = ~np.isfinite(values)
    limit = np.array([ABSURD_DEG if c.endswith("rotation") else ABSURD_UNITS for _, c in owner])
    bad |= np.abs(values) > limit
    if bad.any():
        f, k = (int(x) for x in np.argwhere(bad)[0])
        j, c = owner[k]
        unit = "deg" if c.endswith("rotation") else "units"
        word = lines[line_of[f]].split()[k]
        raise PlannerError(f"{source} line {line_of[f] + 1} (frame {f}, t={f * frame_time:.3f} "
                           f"s): joint {j.name} {c}: {word[:40]} {unit} is "
                           + ("not a finite number" if not np.isfinite(values[f, k]) else
                              f"absurd (beyond ±{limit[k]:g} {unit})"))
    return values


def _is_number(word: str) -> bool:
    try:
        float(word)
    except ValueError:
        return False
    return True


"""inbetween.interchange._bvh_file: a BVH file's skeleton and motion read as written, each
joint turned in its own CHANNELS order (scipy's intrinsic Euler angles as the oracle), and
every broken file refused in one line that names the place and the value."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from inbetween.cli import main
from inbetween.interchange._bvh_file import MAX_BVH_JOINTS, read_bvh
from inbetween.planner import PlannerError

ORDERS = {"A": "ZXY", "B": "XYZ", "C": "YZX"}  # one Euler order per joint


def _chain_text(values: np.ndarray, frame_time: float = 0.04) -> str:
    """A root with positions and three joints, each with its own rotation order."""
    ch = {k: " ".join(f"{a}rotation" for a in order) for k, order in ORDERS.items()}
    rows = "\n".join(" ".join(repr(float(v)) for v in row) for row in values)
    return f"""HIERARCHY
ROOT Root
{{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition {ch['A']}
  JOINT B
  {{
    OFFSET 0 12 3
    CHANNELS 3 {ch['B']}
    JOINT C
    {{
      OFFSET -20 0 0
      CHANNELS 3 {ch['C']}
      End Site
      {{
        OFFSET -15 2 0
      }}
    }}
  }}
}}
MOTION
Frames: {values.shape[0]}
Frame Time: {frame_time!r}
{rows}
"""


def test_each_joint_turns_in_its_channels_order(tmp_path):
    rng = np.random.default_rng(7)
    n = 20
    values = np.column_stack([rng.uniform(-50, 50, (n, 3)), rng.uniform(-170, 170, (n, 9))])
    path = tmp_path / "chain.bvh"
    path.write_text(_chain_text(values))
    take = read_bvh(path)
    assert [j.name for j in take.joints] == ["Root", "B", "C"]
    assert take.joints[2].end_site == (-15.0, 2.0, 0.0)
    assert take.n_frames == n and take.frame_time_s == 0.04
    np.testing.assert_array_equal(take.values, values)  # kept as written, 200° and all
    frames = take.world_from_joint()
    # the oracle: scipy's intrinsic rotations (upper-case order), chained by hand
    rot = {k: Rotation.from_euler(order, values[:, 3 + 3 * i:6 + 3 * i], degrees=True)
           for i, (k, order) in enumerate(ORDERS.items())}
    root = values[:, :3]
    b = root + rot["A"].apply([0, 12, 3])
    c = b + (rot["A"] * rot["B"]).apply([-20, 0, 0])
    np.testing.assert_allclose(frames[:, 1, :3, 3], b, atol=1e-9)
    np.testing.assert_allclose(frames[:, 2, :3, 3], c, atol=1e-9)
    turned = (rot["A"] * rot["B"] * rot["C"]).as_matrix()
    np.testing.assert_allclose(frames[:, 2, :3, :3], turned, atol=1e-12)


def test_a_turn_past_180_degrees_reads_as_written(tmp_path):
    values = np.zeros((4, 12))
    values[:, 3] = [170.0, 190.0, 200.0, 359.0]
    path = tmp_path / "turn.bvh"
    path.write_text(_chain_text(values))
    take = read_bvh(path)
    np.testing.assert_array_equal(take.channel_values(0, "Zrotation", "here"), values[:, 3])


GOOD = _chain_text(np.zeros((3, 12)))


def _swap(old: str, new: str) -> str:
    assert old in GOOD
    return GOOD.replace(old, new, 1)


_ROW = " ".join(["0.0"] * 12)

BROKEN = [
    ("hello world\n", ["not a BVH file", "'hello'"]),
    ("", ["not a BVH file", "nothing"]),
    (_swap("Frames: 3", "Frames: 5"), ["Frames: says 5", "holds 3", "frame 3 (t=0.120 s)"]),
    (_swap("Frames: 3", "Frames: 2"), ["line 26", "3 frame lines", "Frames: says 2"]),
    (GOOD.replace(_ROW, " ".join(["0.0"] * 11), 1), ["line 24", "frame 0", "11 values",
                                                     "12 channels"]),
    (GOOD.replace(_ROW, "0 0 0 0 0 0 0 nan 0 0 0 0", 1),
     ["line 24", "frame 0, t=0.000 s", "joint B Yrotation", "nan", "not a finite number"]),
    (GOOD.replace(_ROW + "\n" + _ROW, _ROW + "\n" + "0 0 0 0 0 0 0 0 0 0 1e9 0", 1),
     ["line 25", "frame 1, t=0.040 s", "joint C Zrotation", "1e9", "absurd"]),
    (GOOD.replace(_ROW, "0 0 0 0 0 0 0 0 0 x 0 0", 1), ["joint C Yrotation", "'x'"]),
    (_swap("Frame Time: 0.04", "Frame Time: 0"), ["Frame Time: 0", "positive"]),
    (_swap("OFFSET -20 0 0", "OFFSET -20 0"), ["line", "joint C OFFSET z", "'CHANNELS'"]),
    (_swap("Xrotation Yrotation Zrotation", "Xrotation Wobble Zrotation"),
     ["'Wobble' is not a BVH channel"]),
    (_swap("MOTION", "MOTON"), ["no MOTION section"]),
]


@pytest.mark.parametrize("text,words", BROKEN, ids=range(len(BROKEN)))
def test_a_broken_file_is_one_line_naming_the_place_and_value(tmp_path, text, words):
    refused_in_one_line(tmp_path / "take.bvh", text, words)


def refused_in_one_line(path, text: str, words) -> None:  # noqa: ANN001
    """``text`` written to ``path`` is refused by the reader with one line that starts with
    the file and holds every one of ``words``."""
    path.write_text(text)
    with pytest.raises(PlannerError) as e:
        read_bvh(path)
    message = str(e.value)
    assert "\n" not in message and message.startswith(str(path))
    for w in words:
        assert w in message, message


def test_a_binary_or_missing_file_is_refused(tmp_path):
    (tmp_path / "x.bvh").write_bytes(b"\x89PNG\x00\xff\xfe")
    with pytest.raises(PlannerError, match="not a BVH file .it is not text"):
        read_bvh(tmp_path / "x.bvh")
    with pytest.raises(PlannerError, match="no such file"):
        read_bvh(tmp_path / "absent.bvh")


# -- the forms exporters write, and hostile files ---------------------------------------------


def _encoded(text: str, *, bom: bool = False, crlf: bool = False, blank: bool = False,
             latin1: bool = False) -> bytes:
    """``text`` with an exporter's quirks: a UTF-8 byte-order mark, CRLF line ends, blank
    lines between MOTION, Frames: and Frame Time:, or Latin-1 bytes (for a name like
    ``Épaule``)."""
    if blank:
        text = text.replace("MOTION\n", "MOTION\n\n  \n").replace("\nFrame Time:",
                                                                 "\n\nFrame Time:")
    if crlf:
        text = text.replace("\n", "\r\n")
    data = text.encode("latin-1" if latin1 else "utf-8")
    return (b"\xef\xbb\xbf" if bom else b"") + data


@pytest.mark.parametrize("quirks", [
    {"bom": True}, {"crlf": True}, {"blank": True}, {"latin1": True},
    {"bom": True, "crlf": True, "blank": True, "latin1": True},
], ids=["BOM", "CRLF", "blank lines", "Latin-1", "all"])
def test_an_exporters_quirks_are_read(tmp_path, quirks):
    values = np.arange(36, dtype=float).reshape(3, 12)
    text = _chain_text(values).replace("JOINT C", "JOINT Épaule")
    path = tmp_path / "take.bvh"
    path.write_bytes(_encoded(text, **quirks))
    take = read_bvh(path)
    assert [j.name for j in take.joints] == ["Root", "B", "Épaule"]  # as read, not mangled
    np.testing.assert_array_equal(take.values, values)
    assert take.frame_time_s == 0.04


def _deep_text(n_joints: int, n_frames: int = 3) -> str:
    """A chain of ``n_joints`` joints, each the child of the one before."""
    lines = ["HIERARCHY", "ROOT J0", "{", "OFFSET 0 0 0",
             "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"]
    for k in range(1, n_joints):
        lines += [f"JOINT J{k}", "{", "OFFSET 0 1 0", "CHANNELS 3 Zrotation Xrotation Yrotation"]
    lines += ["End Site", "{", "OFFSET 0 1 0", "}"] + ["}"] * n_joints
    row = " ".join(["1.5"] * (3 + 3 * n_joints))
    lines += ["MOTION", f"Frames: {n_frames}", "Frame Time: 0.04"] + [row] * n_frames
    return "\n".join(lines) + "\n"


def test_a_2000_deep_hierarchy_is_read_without_recursion(tmp_path):
    path = tmp_path / "deep.bvh"
    path.write_text(_deep_text(2000))
    take = read_bvh(path)
    assert len(take.joints) == 2000 and take.joints[1999].parent == 1998
    tip = take.world_from_joints([1999])
    np.testing.assert_allclose(tip[0, 0], take.world_from_joint()[0, 1999])


def test_a_deep_take_is_imported_through_the_command(tmp_path, capsys):
    """The effector mapping on the last joints of a 2000-deep chain: their frames come
    from the joints' own chains (no recursion, no frames of the whole skeleton)."""
    path = tmp_path / "deep.bvh"
    path.write_text(_deep_text(2000, n_frames=8))
    bvh_map = tmp_path / "map.toml"
    bvh_map.write_text('mapping = "effector"\nunits_m = 0.01\n[effector]\nshoulder = "J1996"\n'
                       'wrist = "J1999"\narm_shoulder = "shoulder_pitch"\n'
                       'axes = ["z", "x", "y"]\nscale = 1.0\ntask = "position"\n')
    out = tmp_path / "clip.toml"
    code = main(["import", str(path), "--arm", "desk6", "--map", str(bvh_map), "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 0 and out.exists() and "Traceback" not in err, err


def test_too_many_joints_is_one_line(tmp_path):
    path = tmp_path / "many.bvh"
    path.write_text(_deep_text(MAX_BVH_JOINTS + 1, n_frames=1))
    with pytest.raises(PlannerError, match=rf"joint J{MAX_BVH_JOINTS}: more than the limit "
                                           rf"of {MAX_BVH_JOINTS} joints"):
        read_bvh(path)


HOSTILE = [
    (_swap("CHANNELS 3 Xrotation", "CHANNELS 1000000 Xrotation"),
     ["joint B", "CHANNELS count '1000000'", "0 to 6"]),
    (_swap("CHANNELS 3 Xrotation", "CHANNELS nan Xrotation"), ["CHANNELS count 'nan'"]),
    (_swap("CHANNELS 3 Xrotation", "CHANNELS -3 Xrotation"), ["CHANNELS count '-3'"]),
    (_swap("Frame Time: 0.04", "Frame Time: -0.04"), ["line 23", "Frame Time: -0.04",
                                                      "positive"]),
    (_swap("Frame Time: 0.04", "Frame Time: nan"), ["Frame Time: nan"]),
    (_swap("Frame Time: 0.04", "Frame Time: fast"), ["Frame Time: fast"]),
    (_swap("Frames: 3", "Frames: 1000000000000"), ["line 22", "Frames: 1000000000000 × 12",
                                                   "limit of 16777216"]),
    (_swap("Frames: 3", "Frames: -3"), ["Frames: '-3' is not a count"]),
    (_swap("Frames: 3", "Frames: 1.5"), ["Frames: '1.5' is not a count"]),
    (_swap("Frames: 3", "Frames: 0"), ["Frames: 0: no motion"]),
    (_swap("Frames: 3\n", ""), ["expected 'Frames: …'"]),
    (GOOD.replace(_ROW, "0 0 0 0 0 0 0 0 0 0 0 inf", 1), ["joint C Xrotation", "inf",
                                                          "not a finite number"]),
    (GOOD.replace(_ROW, "0 0 0 0 0 0 0 0 0 0 0 1e999", 1), ["joint C Xrotation", "1e999"]),
    (_swap("JOINT C", "JOINT B"), ["two joints are named 'B'"]),
    (GOOD[:GOOD.index("MOTION") - 4] + "\nMOTION\n" + GOOD[GOOD.index("Frames"):],
     ["the file ends where"]),
    (GOOD.replace("ROOT Root", "ROOT Root\n" + "{ " * 5000), ["expected 'OFFSET', found '{'"]),
]


@pytest.mark.parametrize("text,words", HOSTILE, ids=range(len(HOSTILE)))
def test_a_hostile_file_is_one_line(tmp_path, capsys, text, words):
    path = tmp_path / "take.bvh"
    refused_in_one_line(path, text, words)
    out = tmp_path / "clip.toml"
    assert main(["import", str(path), "--arm", "desk6", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and str(path) in err
    assert not out.exists()


def test_a_device_a_fifo_or_a_folder_is_not_read(tmp_path):
    os.mkfifo(tmp_path / "pipe.bvh")
    (tmp_path / "dir.bvh").mkdir()
    (tmp_path / "zero.bvh").symlink_to("/dev/zero")
    for name in ("pipe.bvh", "dir.bvh", "zero.bvh"):
        with pytest.raises(PlannerError, match="not a regular file"):
            read_bvh(tmp_path / name)
    with pytest.raises(PlannerError, match="not a regular file"):
        read_bvh(Path("/dev/zero"))


_HOSTILE_WORDS = ["nan", "inf", "-inf", "1e999", "x", "{", "}", "JOINT", "End", "MOTION",
                  "CHANNELS", "99999999999999999999", "-1", "0", "Frames:", "\u00e9", "\0"]


def _mutated(rng: np.random.Generator, kind: int) -> str:
    lines = GOOD.splitlines(keepends=True)
    if kind == 0:  # cut anywhere
        return GOOD[:int(rng.integers(len(GOOD)))]
    if kind == 1:  # a word replaced
        i = int(rng.integers(len(lines)))
        words = lines[i].split() or [""]
        words[int(rng.integers(len(words)))] = _HOSTILE_WORDS[rng.integers(len(_HOSTILE_WORDS))]
        lines[i] = " ".join(words) + "\n"
    elif kind == 2:  # a line left out
        del lines[int(rng.integers(len(lines)))]
    else:  # a line written twice
        i = int(rng.integers(len(lines)))
        lines.insert(i, lines[i])
    return "".join(lines)


def test_a_seeded_fuzz_gives_a_take_or_one_line(tmp_path):
    """160 mutations of a good file (cut, a word replaced by a hostile one, a line dropped,
    a line doubled): a take, or a PlannerError of one line naming the file."""
    rng = np.random.default_rng(23)
    refused = 0
    path = tmp_path / "fuzz.bvh"
    for k in range(160):
        text = _mutated(rng, k % 4)
        path.write_bytes(text.encode("utf-8"))
        try:
            read_bvh(path)
        except PlannerError as e:
            refused += 1
            assert "\n" not in str(e) and str(e).startswith(str(path)), (text, str(e))
        except Exception as e:  # noqa: BLE001 - the point of the test
            pytest.fail(f"mutation {k}: {type(e).__name__}: {e}\n{text}")
    assert refused > 80

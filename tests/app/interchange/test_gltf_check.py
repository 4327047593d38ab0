"""Hostile glTF files (inbetween.interchange._gltf_check, _gltf_io, _files): a valid file
(examples/gltf/desk6_wave.glb) mutated the ways a broken or malicious file is broken, each
refused in one line naming the file and the element, by the reader and by ``inbetween
import`` (exit 2, one line on standard error, nothing written); a seeded fuzz of random
values in random fields, cut files and flipped bytes: a PlannerError or a clip, never
another exception; and the memory a refused file costs, bounded."""

from __future__ import annotations

import base64
import copy
import json
import os
import struct
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from inbetween.cli import main
from inbetween.interchange import import_gltf
from inbetween.interchange._gltf_io import AccessorReader, load_gltf
from inbetween.models import load_arm
from inbetween.planner import PlannerError

ROOT = Path(__file__).resolve().parents[3]
GLB = ROOT / "examples" / "gltf" / "desk6_wave.glb"
MAP = ROOT / "examples" / "gltf" / "desk6_wave.map.toml"


def _split(data: bytes) -> tuple[dict, bytes]:
    """The JSON and the BIN chunk of a GLB (our own reading, for the edits)."""
    n = struct.unpack_from("<I", data, 12)[0]
    m = struct.unpack_from("<I", data, 20 + n)[0]
    return json.loads(data[20:20 + n]), data[28 + n:28 + n + m]


def _glb(doc: dict, blob: bytes | None) -> bytes:
    """A GLB container of ``doc`` and ``blob`` (chunks padded to 4 bytes, spec §4.4)."""
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    chunks = struct.pack("<II", len(text), 0x4E4F534A) + text
    if blob is not None:
        blob = blob + b"\0" * (-len(blob) % 4)
        chunks += struct.pack("<II", len(blob), 0x004E4942) + blob
    return struct.pack("<4sII", b"glTF", 2, 12 + len(chunks)) + chunks


DOC, BLOB = _split(GLB.read_bytes())


class _Work:
    """One case's files: the example's document and buffer to edit, and where to write."""

    def __init__(self, tmp: Path) -> None:
        self.doc = copy.deepcopy(DOC)
        self.blob = bytearray(BLOB)
        self.tmp = tmp

    def glb(self) -> Path:
        path = self.tmp / "take.glb"
        path.write_bytes(_glb(self.doc, bytes(self.blob)))
        return path

    def gltf(self, uri: str | None = None) -> Path:
        """A ``.gltf`` whose buffer is ``uri`` (default: a .bin beside it, written)."""
        if uri is None:
            (self.tmp / "take.bin").write_bytes(bytes(self.blob))
            uri = "take.bin"
        self.doc["buffers"][0]["uri"] = uri
        path = self.tmp / "take.gltf"
        path.write_text(json.dumps(self.doc))
        return path

    def raw(self, data: bytes, suffix: str = ".glb") -> Path:
        path = self.tmp / f"take{suffix}"
        path.write_bytes(data)
        return path

    def floats(self, accessor: int, values: list[float]) -> None:
        """Overwrite an accessor's first float32 values in the buffer."""
        v = self.doc["bufferViews"][self.doc["accessors"][accessor]["bufferView"]]
        at = v.get("byteOffset", 0)
        self.blob[at:at + 4 * len(values)] = np.asarray(values, "<f4").tobytes()

    def append(self, data: bytes) -> int:
        """A new buffer view over ``data`` at the buffer's end; returns its index."""
        self.blob += b"\0" * (-len(self.blob) % 4)
        self.doc["bufferViews"].append({"buffer": 0, "byteOffset": len(self.blob),
                                        "byteLength": len(data)})
        self.blob += data
        self.doc["buffers"][0]["byteLength"] = len(self.blob)
        return len(self.doc["bufferViews"]) - 1


def _set(*steps_and_value) -> Callable[[_Work], Path]:
    """An edit setting one field (``"accessors", 1, "count", -1``) of the GLB's JSON."""
    *steps, key, value = steps_and_value

    def edit(w: _Work) -> Path:
        at = w.doc
        for s in steps:
            at = at[s]
        at[key] = value
        return w.glb()

    return edit


def _do(change: Callable[[_Work], object], write: str = "glb") -> Callable[[_Work], Path]:
    def edit(w: _Work) -> Path:
        change(w)
        return w.glb() if write == "glb" else w.gltf()

    return edit


def _header(offset: int, value: int, fmt: str = "<I") -> Callable[[_Work], Path]:
    def edit(w: _Work) -> Path:
        data = bytearray(_glb(w.doc, bytes(w.blob)))
        struct.pack_into(fmt, data, offset, value)
        return w.raw(bytes(data))

    return edit


def _symlink_out(w: _Work) -> Path:
    outside = w.tmp / "outside"
    inside = w.tmp / "doc"
    outside.mkdir()
    inside.mkdir()
    (outside / "secret.bin").write_bytes(bytes(w.blob))
    (inside / "take.bin").symlink_to(outside / "secret.bin")
    w.tmp = inside
    return w.gltf("take.bin")


def _symlink_dev_zero(w: _Work) -> Path:
    (w.tmp / "zero.bin").symlink_to("/dev/zero")
    return w.gltf("zero.bin")


def _fifo(w: _Work) -> Path:
    os.mkfifo(w.tmp / "pipe.bin")
    return w.gltf("pipe.bin")


def _folder(w: _Work) -> Path:
    (w.tmp / "sub").mkdir()
    return w.gltf("sub")


def _short_bin(w: _Work) -> Path:
    (w.tmp / "take.bin").write_bytes(bytes(w.blob[:100]))
    return w.gltf("take.bin")


def _sparse(indices: list[int] | None, index_type: int = 5125, count: int | None = None,
            values: bool = True) -> Callable[[_Work], Path]:
    """Accessor 1 with a sparse part; ``indices`` written as ``index_type`` data, or None:
    the indices left out."""

    def edit(w: _Work) -> Path:
        n = len(indices) if indices is not None else 1
        sp: dict = {"count": count or n}
        if indices is not None:
            dtype = {5121: "<u1", 5123: "<u2", 5125: "<u4", 5126: "<f4"}[index_type]
            view = w.append(np.asarray(indices, dtype).tobytes())
            sp["indices"] = {"bufferView": view, "componentType": index_type}
        if values:
            sp["values"] = {"bufferView": w.append(np.tile([0, 0, 0, 1], n).astype(
                "<f4").tobytes())}
        w.doc["accessors"][1]["sparse"] = sp
        return w.glb()

    return edit


def _chain(n: int, cycle: bool) -> Callable[[_Work], Path]:
    """``n`` more nodes in a chain under the Tool node, or (``cycle``) in a loop of their
    own that no root reaches."""

    def edit(w: _Work) -> Path:
        first = len(w.doc["nodes"])
        for k in range(n):
            w.doc["nodes"].append({"name": f"extra{k}", "children": [first + k + 1]})
        w.doc["nodes"][-1]["children"] = [first] if cycle else []
        if not cycle:
            w.doc["nodes"][5]["children"] = [first]
        return w.glb()

    return edit


def _deep_json(w: _Work) -> Path:
    text = json.dumps(w.doc)[:-1] + ', "extras": ' + "[" * 100_000 + "]" * 100_000 + "}"
    return w.raw(text.encode(), ".gltf")


# (id, edit, words the message holds). Accessor 1 is the STEP sampler's output: 3 VEC4 float
# in bufferViews[1] (48 bytes); accessor 2 the LINEAR sampler's key times (node Shoulder).
CASES: list[tuple[str, Callable[[_Work], Path], list[str]]] = [
    # strides
    ("stride -16", _set("bufferViews", 1, "byteStride", -16),
     ["bufferViews[1].byteStride", "-16", "4 to 252"]),
    ("stride -10M", _set("bufferViews", 1, "byteStride", -10_000_000),
     ["bufferViews[1].byteStride", "-10000000"]),
    ("stride 2^40", _set("bufferViews", 1, "byteStride", 2**40), ["bufferViews[1].byteStride"]),
    ("stride 256", _set("bufferViews", 1, "byteStride", 256), ["byteStride", "4 to 252"]),
    ("stride misaligned", _set("bufferViews", 1, "byteStride", 18), ["multiple of 4"]),
    ("stride < element", _set("bufferViews", 1, "byteStride", 8),
     ["bufferViews[1].byteStride", "less than accessors[1]'s element of 16 bytes"]),
    ("stride past the view", _set("bufferViews", 1, "byteStride", 32),
     ["accessors[1]", "need 80 bytes", "bufferViews[1]'s byteLength 48"]),
    ("stride 0", _set("bufferViews", 1, "byteStride", 0), ["byteStride", "0 must be 4 to 252"]),
    # counts
    ("count -1", _set("accessors", 1, "count", -1), ["accessors[1].count", "-1"]),
    ("count 0", _set("accessors", 1, "count", 0), ["accessors[1].count", "at least 1"]),
    ("count 10^12", _set("accessors", 1, "count", 10**12), ["accessors[1].count", "limit"]),
    ("count past the view", _set("accessors", 1, "count", 4), ["accessors[1]", "bufferViews[1]"]),
    ("count huge, no view", _do(lambda w: w.doc["accessors"][1].update(
        bufferView=None, count=10**9)), ["accessors[1].count", "limit of 16777216"]),
    ("count true", _set("accessors", 1, "count", True), ["accessors[1].count"]),
    # offsets and lengths
    ("accessor offset past", _set("accessors", 1, "byteOffset", 1000), ["accessors[1]"]),
    ("accessor offset -4", _set("accessors", 1, "byteOffset", -4), ["accessors[1].byteOffset"]),
    ("accessor offset odd", _set("accessors", 1, "byteOffset", 2),
     ["accessors[1].byteOffset", "multiple of the component size 4"]),
    ("view offset past", _set("bufferViews", 7, "byteOffset", 1000),
     ["bufferViews[7]", "beyond buffers[0]"]),
    ("view length 2^62", _set("bufferViews", 7, "byteLength", 2**62), ["bufferViews[7]"]),
    ("view length -1", _set("bufferViews", 7, "byteLength", -1), ["bufferViews[7].byteLength"]),
    ("buffer length 2^40", _set("buffers", 0, "byteLength", 2**40),
     ["buffers[0].byteLength", "limit"]),
    ("buffer longer than the chunk", _set("buffers", 0, "byteLength", 1000),
     ["buffers[0].byteLength", "binary chunk holds 536"]),
    ("view's buffer missing", _set("bufferViews", 0, "buffer", 3), ["bufferViews[0].buffer"]),
    ("accessor's view missing", _set("accessors", 0, "bufferView", 99),
     ["accessors[0].bufferView", "99"]),
    ("accessor's view -1", _set("accessors", 0, "bufferView", -1), ["accessors[0].bufferView"]),
    ("no binary chunk", lambda w: w.raw(_glb(w.doc, None)), ["buffers[0]", "no uri"]),
    # buffer URIs
    ("uri absolute", lambda w: w.gltf("/etc/passwd"), ["buffers[0].uri", "absolute"]),
    ("uri /dev/zero", lambda w: w.gltf("/dev/zero"), ["buffers[0].uri", "absolute"]),
    ("uri file:", lambda w: w.gltf("file:///etc/passwd"), ["buffers[0].uri", "absolute"]),
    ("uri ../..", lambda w: w.gltf("../../etc/passwd"), ["buffers[0].uri", "'..'"]),
    ("uri %2E%2E", lambda w: w.gltf("%2E%2E/%2E%2E/x.bin"), ["buffers[0].uri", "'..'"]),
    ("uri a link out", _symlink_out, ["buffers[0].uri", "outside the document's folder"]),
    ("uri a link to /dev/zero", _symlink_dev_zero, ["buffers[0].uri", "outside", "/dev/zero"]),
    ("uri a FIFO", _fifo, ["buffers[0].uri", "not a regular file"]),
    ("uri a folder", _folder, ["buffers[0].uri", "not a regular file"]),
    ("uri missing", lambda w: w.gltf("absent.bin"), ["buffers[0].uri", "no such file"]),
    ("uri short", _short_bin, ["buffers[0].uri", "holds 100 bytes", "536"]),
    ("data uri not base64", lambda w: w.gltf("data:application/octet-stream,abc"),
     ["buffers[0].uri", "not base64"]),
    ("data uri short", lambda w: w.gltf("data:application/octet-stream;base64,"
                                        + base64.b64encode(b"0123456789").decode()),
     ["buffers[0].uri", "fewer than its byteLength 536"]),
    ("data uri garbage", lambda w: w.gltf("data:application/octet-stream;base64," + "@" * 800),
     ["buffers[0].uri", "not valid base64"]),
    # sparse accessors
    ("sparse without indices", _sparse(None), ["accessors[1].sparse.indices", "missing"]),
    ("sparse without values", _sparse([1], values=False), ["accessors[1].sparse.values"]),
    ("sparse indices no view", _do(lambda w: w.doc["accessors"][1].update(sparse={
        "count": 1, "indices": {"componentType": 5125}, "values": {"bufferView": 0}})),
     ["accessors[1].sparse.indices.bufferView", "missing"]),
    ("sparse count > count", _sparse([0, 1, 2, 3, 4]), ["accessors[1].sparse.count", "5"]),
    ("sparse float indices", _sparse([1], index_type=5126),
     ["accessors[1].sparse.indices.componentType", "5126"]),
    ("sparse index out of range", _sparse([7]),
     ["accessors[1].sparse.indices[0]", "7", "outside 0..2"]),
    ("sparse indices not increasing", _sparse([2, 1], index_type=5123),
     ["accessors[1].sparse.indices[1]", "does not come after 2"]),
    ("sparse indices past the view", _sparse([1], count=3),
     ["accessors[1].sparse.indices", "need 12 bytes"]),
    # nodes
    ("nodes a cycle", _set("nodes", 5, "children", [0]), ["nodes[0]", "cycle"]),
    ("node its own child", _set("nodes", 5, "children", [5]), ["nodes[5].children[0]"]),
    ("node two parents", _set("nodes", 5, "children", [2]),
     ["nodes[5].children[0]", "already has the parent 1"]),
    ("node child missing", _set("nodes", 5, "children", [99]), ["nodes[5].children[0]", "99"]),
    ("a 1500-node cycle", _chain(1500, cycle=True), ["cycle"]),
    ("node rotation NaN", _set("nodes", 2, "rotation", [float("nan"), 0, 0, 1]),
     ["nodes[2].rotation[0]", "nan"]),
    ("node rotation zero", _set("nodes", 2, "rotation", [0, 0, 0, 0]),
     ["nodes[2].rotation", "not a rotation"]),
    ("node translation short", _set("nodes", 2, "translation", [0, 1]),
     ["nodes[2].translation"]),
    # the GLB container
    ("glb cut in half", lambda w: w.raw(GLB.read_bytes()[:len(GLB.read_bytes()) // 2]),
     ["GLB header says"]),
    ("glb of 10 bytes", lambda w: w.raw(GLB.read_bytes()[:10]), ["GLB container of 10 bytes"]),
    ("glb version 1", _header(4, 1), ["GLB version 1"]),
    ("glb length wrong", _header(8, 999_999), ["GLB header says 999999 bytes"]),
    ("glb JSON chunk 2^31", _header(12, 2**31), ["GLB chunk 0", "chunkLength 2147483648"]),
    ("glb BIN chunk too long", lambda w: _header(
        20 + struct.unpack_from("<I", _glb(w.doc, bytes(w.blob)), 12)[0], 10**6)(w),
     ["GLB chunk 1", "chunkLength 1000000"]),
    ("glb first chunk not JSON", _header(16, 0x004E4942), ["first GLB chunk is not JSON"]),
    ("glb chunk header cut", lambda w: w.raw(_patch_total(_glb(w.doc, bytes(w.blob)) + b"\0" * 4)),
     ["8-byte header is cut off"]),
    # JSON
    ("JSON nested 100000 deep", _deep_json, ["nests 100001 levels", "limit of 64"]),
    ("JSON of 100001 objects", lambda w: w.raw(json.dumps(dict(
        w.doc, extras=[{}] * 100_001)).encode(), ".gltf"), ["objects", "limit of 100000"]),
    ("JSON not an object", lambda w: w.raw(b"[1, 2]", ".gltf"), ["not a glTF 2.0 file"]),
    ("JSON not UTF-8", lambda w: w.raw(b'{"asset": {"version": "2.0\xff"}}', ".gltf"),
     ["not a glTF 2.0 file"]),
    ("JSON accessors a number", _set("accessors", 5), ["not a glTF 2.0 file"]),
    ("asset version 1", _set("asset", "version", "1.0"), ["asset.version '1.0'"]),
    # component types
    ("componentType 5124", _set("accessors", 1, "componentType", 5124),
     ["accessors[1].componentType", "5124"]),
    ("componentType true", _set("accessors", 1, "componentType", True),
     ["accessors[1].componentType"]),
    ("type VEC5", _set("accessors", 1, "type", "VEC5"), ["accessors[1].type", "VEC5"]),
    ("MAT2 of bytes", _do(lambda w: w.doc["accessors"][1].update(type="MAT2",
                                                                 componentType=5121)),
     ["accessors[1]", "MAT2"]),
    ("normalized float", _set("accessors", 1, "normalized", True), ["accessors[1].normalized"]),
    ("min NaN", _set("accessors", 0, "min", [float("nan")]), ["accessors[0].min[0]", "nan"]),
    ("max inf", _set("accessors", 0, "max", [float("inf")]), ["accessors[0].max[0]", "inf"]),
    ("min of 2", _set("accessors", 0, "min", [0, 0]), ["accessors[0].min"]),
    # animation samplers and channels
    ("output count < input", _set("accessors", 1, "count", 2),
     ["animations[0].samplers[0]", "3 key times", "2 output values"]),
    ("cubic counted as linear", _set("animations", 0, "samplers", 2, "interpolation", "LINEAR"),
     ["animations[0].samplers[2]", "3 key times", "9 output values"]),
    ("input a VEC4", _set("animations", 0, "samplers", 0, "input", 1),
     ["animations[0].samplers[0].input", "VEC4"]),
    ("input missing", _set("animations", 0, "samplers", 0, "input", 99),
     ["animations[0].samplers[0].input", "99"]),
    ("output scalar", _set("animations", 0, "samplers", 0, "output", 0),
     ["animations[0].samplers[0].output", "1 components"]),
    ("sampler missing", _set("animations", 0, "channels", 0, "sampler", 9),
     ["animations[0].channels[0].sampler", "9"]),
    ("target node missing", _set("animations", 0, "channels", 0, "target", "node", 99),
     ["animations[0].channels[0].target.node"]),
    ("target path bogus", _set("animations", 0, "channels", 0, "target", "path", "rotate"),
     ["animations[0].channels[0].target.path", "rotate"]),
    ("interpolation bogus", _set("animations", 0, "samplers", 0, "interpolation", "SMOOTH"),
     ["animations[0].samplers[0].interpolation", "SMOOTH"]),
    ("time NaN", _do(lambda w: w.floats(2, [0.0, float("nan")])),
     ["node Shoulder rotation", "key 1", "nan"]),
    ("time inf", _do(lambda w: w.floats(2, [0.0, float("inf")])),
     ["node Shoulder rotation", "key 1", "inf"]),
    ("times back", _do(lambda w: w.floats(2, [0.0, 3.5])),
     ["node Shoulder rotation", "key 2", "does not come after"]),
    ("time before 0", _do(lambda w: w.floats(2, [-1.0])), ["node Shoulder rotation", "key 0"]),
]


def _patch_total(data: bytes) -> bytes:
    out = bytearray(data)
    struct.pack_into("<I", out, 8, len(out))
    return bytes(out)


@pytest.fixture(scope="module")
def arm():
    return load_arm("desk6")


def _one_line(message: str, path: Path, words: list[str]) -> None:
    assert "\n" not in message and "Traceback" not in message, message
    assert str(path) in message, message
    for w in words:
        assert w in message, message


@pytest.mark.parametrize("edit, words", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_a_hostile_file_is_one_line_from_the_reader_and_the_command(tmp_path, capsys, arm,
                                                                    edit, words):
    path = edit(_Work(tmp_path))
    with pytest.raises(PlannerError) as e:
        import_gltf(path, arm, MAP)
    _one_line(str(e.value), path, words)
    out = tmp_path / "clip.toml"
    code = main(["import", str(path), "--arm", "desk6", "--map", str(MAP), "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith("inbetween import: error: ") and str(path) in err
    assert not out.exists()


def test_a_deep_node_tree_is_read_without_recursion(tmp_path, arm):
    """1500 nodes in a chain under the rig (more than Python's 1000 frames of recursion):
    the tree check walks it without recursing."""
    path = _chain(1500, cycle=False)(_Work(tmp_path))
    tracks = import_gltf(path, arm, MAP).clip.tracks
    assert tracks == import_gltf(GLB, arm, MAP).clip.tracks


def test_a_strided_view_a_sparse_part_and_a_longer_bin_read_right(tmp_path):
    """The reader's slices: accessor 1's VEC4s laid every 32 bytes with junk between, a
    sparse part replacing element 1, a ``.bin`` beside with bytes past its byteLength."""
    w = _Work(tmp_path)
    base = np.frombuffer(BLOB, "<f4", 12, DOC["bufferViews"][1]["byteOffset"]).reshape(3, 4)
    rows = np.full((3, 8), 99.0, "<f4")
    rows[:, :4] = base
    view = w.append(rows.tobytes()[:-16])  # the last row's padding left out, as is legal
    w.doc["bufferViews"][view]["byteStride"] = 32
    w.doc["accessors"][1]["bufferView"] = view
    index_view = w.append(np.array([1], "<u1").tobytes())
    value_view = w.append(np.array([0.5, 0.5, 0.5, 0.5], "<f4").tobytes())
    w.doc["accessors"][1]["sparse"] = {"count": 1, "indices": {
        "bufferView": index_view, "componentType": 5121}, "values": {"bufferView": value_view}}
    path = w.gltf()
    (tmp_path / "take.bin").write_bytes(bytes(w.blob) + b"\xff" * 64)
    doc, blob = load_gltf(path)
    got = AccessorReader(doc, path, blob).read(1)
    want = base.astype(float)
    want[1] = 0.5
    np.testing.assert_array_equal(got, want)


_HOSTILE_VALUES = [-1, -16, -(2**31), 2**31, 2**63, 0, 1, 3, 7, 253, 10**12, None, "x", 1.5,
                   True, [], {}, float("nan")]


def _int_fields(doc, at=()) -> list[tuple]:
    """Every place in the JSON that holds an integer (the fields a fuzz changes)."""
    out = []
    items = doc.items() if isinstance(doc, dict) else enumerate(doc) if isinstance(
        doc, list) else ()
    for k, v in items:
        if isinstance(v, int) and not isinstance(v, bool):
            out.append((*at, k))
        elif isinstance(v, (dict, list)):
            out.extend(_int_fields(v, (*at, k)))
    return out


def _fuzz_cases(n: int, seed: int) -> list[tuple[str, bytes]]:
    rng = np.random.default_rng(seed)
    fields = _int_fields(DOC)
    data = GLB.read_bytes()
    cases = []
    for k in range(n):
        kind = k % 4
        if kind < 2:  # one or two integer fields set to hostile values
            doc = copy.deepcopy(DOC)
            for _ in range(kind + 1):
                field = fields[rng.integers(len(fields))]
                at = doc
                for s in field[:-1]:
                    at = at[s]
                at[field[-1]] = _HOSTILE_VALUES[rng.integers(len(_HOSTILE_VALUES))]
            cases.append((f"set {field}", _glb(doc, BLOB)))
        elif kind == 2:  # cut anywhere
            cut = int(rng.integers(0, len(data)))
            cases.append((f"cut at {cut}", data[:cut]))
        else:  # bytes flipped anywhere (header, JSON or data)
            flipped = bytearray(data)
            for at in rng.integers(0, len(data), 3):
                flipped[at] ^= 1 << int(rng.integers(8))
            cases.append(("flipped", bytes(flipped)))
    return cases


def test_a_seeded_fuzz_gives_a_clip_or_one_line(tmp_path, arm):
    """200 random mutations (hostile values in integer fields, cuts, flipped bits): each
    file is imported or refused with a PlannerError of one line naming it; no other
    exception escapes."""
    refused = 0
    for k, (what, data) in enumerate(_fuzz_cases(200, seed=23)):
        path = tmp_path / f"fuzz{k}.glb"
        path.write_bytes(data)
        try:
            import_gltf(path, arm, MAP)
        except PlannerError as e:
            refused += 1
            assert "\n" not in str(e) and str(path) in str(e), (what, str(e))
        except Exception as e:  # noqa: BLE001 - the point of the test
            pytest.fail(f"{what}: {type(e).__name__}: {e}")
    assert refused > 100  # most mutations break the file; the rest leave a readable one


_MEMORY_PROBE = """
import json, resource, sys
from pathlib import Path
from inbetween.interchange._gltf_io import AccessorReader, load_gltf
from inbetween.planner import PlannerError
path = Path(sys.argv[1])
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
try:
    doc, blob = load_gltf(path)
    reader = AccessorReader(doc, path, blob)
    for i in range(len(doc.accessors)):
        reader.read(i)
    message = None
except PlannerError as e:
    message = str(e)
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"message": message, "grew_kib": after - before}))
"""


@pytest.mark.parametrize("edit", [
    _do(lambda w: w.doc["accessors"][1].update(bufferView=None, count=10**9)),
    _symlink_dev_zero,
    _deep_json,
], ids=["count 10^9 without data", "a link to /dev/zero", "JSON 100000 deep"])
def test_a_refused_file_costs_little_memory(tmp_path, edit):
    path = edit(_Work(tmp_path))
    run = subprocess.run([sys.executable, "-c", _MEMORY_PROBE, str(path)], capture_output=True,
                         text=True, check=True)
    result = json.loads(run.stdout)
    assert result["message"] is not None and str(path) in result["message"]
    assert result["grew_kib"] < 200 * 1024  # before the checks: 32 GB, or until memory ran out

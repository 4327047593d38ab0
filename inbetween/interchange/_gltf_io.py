"""glTF files through pygltflib: reading and writing accessor data as numpy arrays.

pygltflib parses and writes the file (JSON and the binary GLB container); what it leaves to
its user is the bytes behind an accessor. :class:`AccessorReader` turns an accessor into a
float64 array (strides, normalised integers, sparse substitution as the glTF 2.0 spec
§3.6.2 and §3.11 say), :class:`BufferWriter` packs arrays into one binary buffer with the
alignment the spec asks for (4-byte accessor offsets) and the ``min``/``max`` the validator
checks.

glTF accessors hold float32, whose rounding (about 1e-7 rad on an angle, 2e-7 s on a time
of a few seconds) is coarser than a clip's keys. An animation sampler written here also
carries a float64 copy of its input and output in the same buffer (bufferViews named in
the sampler's ``extras``); a reader uses the copy only where every value rounds to exactly
the float32 value stored, so a file edited by another tool (which drops the sampler's
extras, or changes the float32 data) is read from its float32 data.
"""

from __future__ import annotations

import base64
import re
import struct
from pathlib import Path

import numpy as np
import pygltflib

from inbetween.planner import PlannerError

from ._files import read_limited, resolve_inside
from ._gltf_check import (
    COMPONENT_DTYPES,
    COMPONENTS,
    MAX_BUFFER_BYTES,
    MAX_GLTF_FILE_BYTES,
    MAX_JSON_DEPTH,
    MAX_JSON_OBJECTS,
    check_document,
)

__all__ = ["AccessorReader", "BufferWriter", "FLOAT64_EXTRA", "Y_UP_FROM_Z_UP", "load_gltf",
           "gltf_bytes"]

#: The glTF frame (Y up, spec §3.4) from a Z-up frame (MuJoCo, Blender):
#: ``(x, y, z) → (x, z, −y)``, a turn of −90° about x. Blender's exporter applies the same.
Y_UP_FROM_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
Y_UP_FROM_Z_UP.flags.writeable = False

#: The key of a sampler's ``extras`` that names the float64 copies of its data.
FLOAT64_EXTRA = "inbetween_float64"

#: The GLB container (spec §4.4): a 12-byte header, then chunks of (length, type, data).
_GLB_MAGIC, _GLB_JSON, _GLB_BIN = b"glTF", 0x4E4F534A, 0x004E4942
# Spec §3.11 "normalized": c / (2^(bits−1) − 1) clamped at −1 (signed), c / (2^bits − 1).
_NORMALISE = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0}
# A JSON string, written so the regular expression repeats single characters (fast on a
# data URI of many MB).
_JSON_STRING = re.compile(rb'"[^"\\]*(?:\\.[^"\\]*)*"')


def _glb_chunks(path: Path, data: bytes) -> tuple[bytes, bytes | None]:
    """``(JSON chunk, BIN chunk or None)`` of a GLB container, every length checked."""
    if len(data) < 20:
        raise PlannerError(f"{path}: a GLB container of {len(data)} bytes (its header and "
                           "first chunk header need 20)")
    version, total = struct.unpack_from("<II", data, 4)
    if version != 2:
        raise PlannerError(f"{path}: GLB version {version}, not 2 (not a glTF 2.0 file)")
    if total != len(data):
        raise PlannerError(f"{path}: the GLB header says {total} bytes, the file holds "
                           f"{len(data)} (truncated or padded)")
    chunks: list[tuple[int, bytes]] = []
    at = 12
    while at < total:
        if at + 8 > total:
            raise PlannerError(f"{path}: GLB chunk {len(chunks)} at byte {at}: its 8-byte "
                               f"header is cut off at the file's end ({total} bytes)")
        length, kind = struct.unpack_from("<II", data, at)
        if at + 8 + length > total:
            raise PlannerError(f"{path}: GLB chunk {len(chunks)} at byte {at}: chunkLength "
                               f"{length} reaches beyond the file's {total} bytes")
        chunks.append((kind, data[at + 8:at + 8 + length]))
        at += 8 + length
    if not chunks or chunks[0][0] != _GLB_JSON:
        raise PlannerError(f"{path}: the first GLB chunk is not JSON (glTF 2.0 §4.4.3)")
    bins = [c for k, c in chunks[1:] if k == _GLB_BIN]
    if len(bins) > 1 or (bins and chunks[1][0] != _GLB_BIN):
        raise PlannerError(f"{path}: a GLB with its BIN chunk not second, or two of them")
    return chunks[0][1], bins[0] if bins else None


def json_shape(text: bytes) -> tuple[int, int]:
    """``(deepest nesting, objects)`` of JSON ``text``: the levels of arrays and objects and
    the number of objects, strings skipped."""
    bare = np.frombuffer(_JSON_STRING.sub(b'""', text), dtype=np.uint8)
    deepest, level, objects = 0, 0, 0
    for at in range(0, bare.size, 2**20):  # in slices: bounded memory on a file of brackets
        part = bare[at:at + 2**20]
        opens = part == 123                                               # {
        objects += int(np.count_nonzero(opens))
        step = ((opens | (part == 91)).astype(np.int32)                   # [
                - ((part == 93) | (part == 125)))                         # ] }
        levels = level + np.cumsum(step)
        deepest = max(deepest, int(levels.max(initial=level)))
        level = int(levels[-1]) if levels.size else level
    return deepest, objects


def load_gltf(path: Path) -> tuple[pygltflib.GLTF2, bytes | None]:
    """Parse and check a ``.glb`` or ``.gltf`` file; anything else is a one-line error.

    The file is read whole only when it is a regular file under ``MAX_GLTF_FILE_BYTES``; a
    GLB container is split by our own reading of its chunk lengths (each checked against the
    file), the JSON's nesting is checked before it is parsed, and the document is checked
    by :func:`check_document` before any data is read.

    Args:
        path: the file.

    Returns:
        ``(document, the GLB's binary chunk or None)``.

    Raises:
        PlannerError: a missing or unreadable file, one that is not glTF 2.0, or a broken
            element, naming the file, the element, the value and the limit.
    """
    data = read_limited(path, MAX_GLTF_FILE_BYTES, str(path))
    blob = None
    if data[:4] == _GLB_MAGIC:
        json_bytes, blob = _glb_chunks(path, data)
    else:
        json_bytes = data[3:] if data[:3] == b"\xef\xbb\xbf" else data
        if not json_bytes.lstrip()[:1] == b"{":
            raise PlannerError(f"{path}: not a glTF 2.0 file: neither a GLB container nor "
                               "glTF JSON")
    del data
    depth, objects = json_shape(json_bytes)
    if depth > MAX_JSON_DEPTH:
        raise PlannerError(f"{path}: its JSON nests {depth} levels deep, more than the limit "
                           f"of {MAX_JSON_DEPTH}")
    if objects > MAX_JSON_OBJECTS:
        raise PlannerError(f"{path}: its JSON holds {objects} objects, more than the limit of "
                           f"{MAX_JSON_OBJECTS}")
    try:
        doc = pygltflib.GLTF2.from_json(json_bytes.decode("utf-8"))
    except Exception as e:  # pygltflib raises what its parsers raise (json, int(), KeyError)
        reason = " ".join(str(e).split())[:160] or type(e).__name__
        raise PlannerError(f"{path}: not a glTF 2.0 file: {reason}") from None
    asset = getattr(doc, "asset", None)
    version = getattr(asset, "version", None)
    if not isinstance(version, str) or not version.startswith("2"):
        raise PlannerError(f"{path}: not a glTF 2.0 file (asset.version {version!r})")
    check_document(doc, path, None if blob is None else len(blob))
    return doc, blob


class AccessorReader:
    """The data behind a checked document's accessors, as float64 arrays ``(count,
    components)``.

    Args:
        doc: the document, checked by :func:`check_document` (``load_gltf`` does).
        path: the file it came from (external buffers are relative to it; messages name it).
        blob: a GLB's binary chunk, or ``None``.
    """

    def __init__(self, doc: pygltflib.GLTF2, path: Path, blob: bytes | None = None) -> None:
        self.doc = doc
        self.path = path
        self.blob = blob
        self._buffers: dict[int, bytes] = {}

    def fail(self, message: str) -> PlannerError:
        return PlannerError(f"{self.path}: {message}")

    def buffer(self, index: int) -> bytes:
        """The bytes of buffer ``index`` (the GLB chunk, a data URI or a file beside), exactly
        its ``byteLength`` of them."""
        if index in self._buffers:
            return self._buffers[index]
        buf = self.doc.buffers[index]
        where = f"buffers[{index}]"
        n = buf.byteLength
        if buf.uri is None:
            data = self.blob
            if data is None:
                raise self.fail(f"{where} has no uri and there is no GLB binary chunk")
        elif buf.uri.startswith("data:"):
            try:
                data = base64.b64decode(buf.uri.partition(",")[2], validate=True)
            except ValueError:
                raise self.fail(f"{where}.uri: its data: URI is not valid base64") from None
        else:
            target = resolve_inside(self.path.parent, buf.uri, f"{self.path}: {where}.uri")
            data = read_limited(target, MAX_BUFFER_BYTES,
                                f"{self.path}: {where}.uri {buf.uri!r}", exact_bytes=n)
        if len(data) < n:
            raise self.fail(f"{where} holds {len(data)} bytes, fewer than its byteLength {n}")
        self._buffers[index] = bytes(data[:n])
        return self._buffers[index]

    def buffer_view(self, index: int) -> tuple[bytes, int, int, int | None]:
        """``(buffer bytes, offset, length, byteStride)`` of buffer view ``index`` (checked)."""
        view = self.doc.bufferViews[index]
        return self.buffer(view.buffer), view.byteOffset or 0, view.byteLength, view.byteStride

    def _elements(self, view_index: int, extra_offset: int, count: int, dtype: str,
                  n: int) -> np.ndarray:
        """``count`` elements of ``n`` components from a buffer view, ``(count, n)``: plain
        slices of bytes whose range :func:`check_document` has checked."""
        data, offset, length, stride = self.buffer_view(view_index)
        item = np.dtype(dtype).itemsize * n
        stride = stride or item
        start = offset + extra_offset
        need = stride * (count - 1) + item
        if extra_offset + need > length or count < 1:  # check_document rules it out
            raise self.fail(f"bufferViews[{view_index}]: {count} elements of {item} bytes "
                            f"reach beyond its {length} bytes")
        if stride == item:
            return np.frombuffer(data, dtype=dtype, count=count * n, offset=start).reshape(
                count, n)
        # Rows of `stride` bytes, the first `item` of each: the last row is short, so it is
        # padded to a whole row before the reshape (a copy of at most the view's bytes).
        raw = np.frombuffer(data, dtype=np.uint8, count=need, offset=start)
        rows = np.concatenate([raw, np.zeros(stride - item, np.uint8)]).reshape(count, stride)
        return np.ascontiguousarray(rows[:, :item]).view(dtype).reshape(count, n)

    def read(self, index: int) -> np.ndarray:
        """Accessor ``index`` as float64 ``(count, components)`` (normalised ints in [−1, 1])."""
        if not isinstance(index, int) or not 0 <= index < len(self.doc.accessors):
            raise self.fail(f"accessors[{index}] does not exist")
        acc = self.doc.accessors[index]
        n, dtype = COMPONENTS[acc.type], COMPONENT_DTYPES[acc.componentType]
        if acc.bufferView is None:
            out = np.zeros((acc.count, n))
        else:
            out = self._elements(acc.bufferView, acc.byteOffset or 0, acc.count, dtype,
                                 n).astype(float)
        if acc.normalized and acc.componentType in _NORMALISE:
            out = np.maximum(out / _NORMALISE[acc.componentType], -1.0)
        if acc.sparse is not None:
            sp = acc.sparse
            where = np.asarray(self._elements(
                sp.indices.bufferView, sp.indices.byteOffset or 0, sp.count,
                COMPONENT_DTYPES[sp.indices.componentType], 1)[:, 0], dtype=np.int64)
            if where.size and (where.min() < 0 or where.max() >= acc.count):
                k = int(np.argmax((where < 0) | (where >= acc.count)))
                raise self.fail(f"accessors[{index}].sparse.indices[{k}]: {where[k]} lies "
                                f"outside 0..{acc.count - 1} (its count)")
            back = np.flatnonzero(np.diff(where) <= 0)
            if back.size:
                k = int(back[0]) + 1
                raise self.fail(f"accessors[{index}].sparse.indices[{k}]: {where[k]} does not "
                                f"come after {where[k - 1]} (glTF 2.0 §3.6.2.3: increasing)")
            new = self._elements(sp.values.bufferView, sp.values.byteOffset or 0, sp.count,
                                 dtype, n).astype(float)
            if acc.normalized and acc.componentType in _NORMALISE:
                new = np.maximum(new / _NORMALISE[acc.componentType], -1.0)
            out[where] = new
        return out

    def float64_copy(self, extras: object, key: str, stored: np.ndarray) -> np.ndarray:
        """The float64 copy of ``stored`` named by ``extras[FLOAT64_EXTRA][key]``, if it
        rounds to exactly the float32 values ``stored``; else ``stored`` itself."""
        if not isinstance(extras, dict):
            return stored
        views = extras.get(FLOAT64_EXTRA)
        view = views.get(key) if isinstance(views, dict) else None
        if not isinstance(view, int) or isinstance(view, bool) or \
                not 0 <= view < len(self.doc.bufferViews):
            return stored
        try:
            data, offset, length, _ = self.buffer_view(view)
        except PlannerError:
            return stored
        if length != stored.size * 8:
            return stored
        copy = np.frombuffer(data, dtype="<f8", count=stored.size, offset=offset).reshape(
            stored.shape)
        if np.array_equal(copy.astype(np.float32).astype(float), stored):
            return copy.astype(float)
        return stored


class BufferWriter:
    """Packs arrays into one binary buffer and the accessors that read them."""

    def __init__(self, doc: pygltflib.GLTF2) -> None:
        self.doc = doc
        self.blob = bytearray()

    def _view(self, data: bytes, target: int | None = None) -> int:
        self.blob += b"\0" * (-len(self.blob) % 4)  # spec §3.6.2.4: aligned accessors
        self.doc.bufferViews.append(pygltflib.BufferView(
            buffer=0, byteOffset=len(self.blob), byteLength=len(data), target=target))
        self.blob += data
        return len(self.doc.bufferViews) - 1

    def accessor(self, values: np.ndarray, kind: str, *, target: int | None = None,
                 bounds: bool = True) -> int:
        """A float32 accessor over ``values`` ``(count, components)`` (``kind`` a glTF type
        such as ``"VEC3"``), with ``min``/``max`` of the stored float32 values."""
        v = np.ascontiguousarray(np.asarray(values, dtype="<f4").reshape(len(values), -1))
        view = self._view(v.tobytes(), target)
        acc = pygltflib.Accessor(bufferView=view, componentType=pygltflib.FLOAT,
                                 count=int(v.shape[0]), type=kind)
        if bounds:
            acc.min = [float(x) for x in v.min(axis=0)]
            acc.max = [float(x) for x in v.max(axis=0)]
        self.doc.accessors.append(acc)
        return len(self.doc.accessors) - 1

    def indices(self, triangles: np.ndarray) -> int:
        """An index accessor (unsigned short or int) over ``triangles`` ``(m, 3)``."""
        flat = np.asarray(triangles).reshape(-1)
        small = flat.max(initial=0) < 65535
        data = flat.astype("<u2" if small else "<u4")
        view = self._view(data.tobytes(), pygltflib.ELEMENT_ARRAY_BUFFER)
        self.doc.accessors.append(pygltflib.Accessor(
            bufferView=view, count=int(flat.size), type="SCALAR",
            componentType=pygltflib.UNSIGNED_SHORT if small else pygltflib.UNSIGNED_INT))
        return len(self.doc.accessors) - 1

    def float64_view(self, values: np.ndarray) -> int:
        """A buffer view of ``values`` as little-endian float64 (the exact copy)."""
        return self._view(np.ascontiguousarray(values, dtype="<f8").tobytes())

    def finish(self) -> None:
        """Attach the packed buffer to the document (as its GLB binary chunk)."""
        self.blob += b"\0" * (-len(self.blob) % 4)
        self.doc.buffers = [pygltflib.Buffer(byteLength=len(self.blob))]
        self.doc.set_binary_blob(bytes(self.blob))


def gltf_bytes(doc: pygltflib.GLTF2, suffix: str) -> bytes:
    """The document as a file's bytes: GLB for ``.glb``, JSON with the buffer embedded as
    a data URI for ``.gltf`` (one self-contained file either way)."""
    if suffix == ".glb":
        return b"".join(doc.save_to_bytes())
    import base64

    blob = doc.binary_blob() or b""
    doc.buffers[0].uri = ("data:application/octet-stream;base64,"
                          + base64.b64encode(blob).decode("ascii"))
    doc.set_binary_blob(None)
    return doc.gltf_to_json().encode("utf-8")

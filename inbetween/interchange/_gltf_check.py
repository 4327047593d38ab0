"""A glTF document checked before any of its data is touched: every buffer, buffer view,
accessor (and its sparse part), node and animation sampler against the spec's rules and
against the bytes it points into, with the limits below.

pygltflib parses the JSON into dataclasses but checks no value: a ``byteStride`` of −16 or a
``count`` of −1 or 10¹² reach the reader as written. After :func:`check_document` every
range an accessor reads lies inside its buffer view, every buffer view inside its buffer's
declared ``byteLength``, and each size is under a named limit, so the reader slices plain
bytes (no ``as_strided`` on a stride from a file). A broken element is one
:class:`~inbetween.planner.PlannerError` line naming the file, the element
(``bufferViews[1].byteStride``), the value and the rule or limit.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pygltflib

from inbetween.planner import PlannerError

from ._files import resolve_inside

__all__ = ["COMPONENTS", "COMPONENT_DTYPES", "MAX_ACCESSOR_VALUES", "MAX_BUFFER_BYTES",
           "MAX_BYTE_STRIDE", "MAX_GLTF_FILE_BYTES", "MAX_JSON_DEPTH", "MAX_JSON_OBJECTS",
           "check_document", "element_bytes"]

#: The largest ``.glb``/``.gltf`` file read (bytes). A motion file with an arm's meshes is a
#: few MB; a character from Blender with textures embedded tens of MB.
MAX_GLTF_FILE_BYTES = 128 * 2**20
#: The largest buffer (its ``byteLength``, bytes), embedded, in a data: URI or beside.
MAX_BUFFER_BYTES = 128 * 2**20
#: The most values (``count × components``) one accessor may hold: 16.7 M, 128 MB as the
#: float64 array the reader makes (an hour of a 60 Hz quaternion track is 0.9 M).
MAX_ACCESSOR_VALUES = 2**24
#: The deepest nesting of JSON arrays and objects: glTF itself nests 5 deep; extras from
#: other tools a few more. Python's JSON parser recurses once per level.
MAX_JSON_DEPTH = 64
#: The most JSON objects (nodes, accessors, samplers, … one or two each). pygltflib makes a
#: dataclass of each, measured 0.4-0.5 ms apiece, so the limit bounds the parse at under a
#: minute; a rig of 300 bones with 10 actions of 3 channels each is about 60 000.
MAX_JSON_OBJECTS = 100_000
#: The spec's limit on ``bufferView.byteStride`` (bytes, §5.11, a multiple of 4 from 4).
MAX_BYTE_STRIDE = 252

#: glTF ``type`` → components per element.
COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
#: glTF ``componentType`` → little-endian numpy dtype (5124, a 32-bit signed int, is not
#: in glTF 2.0).
COMPONENT_DTYPES = {5120: "<i1", 5121: "<u1", 5122: "<i2", 5123: "<u2", 5125: "<u4",
                    5126: "<f4"}
_SPARSE_INDEX_TYPES = (5121, 5123, 5125)
_PATH_WIDTH = {"translation": 3, "rotation": 4, "scale": 3}
_INTERPOLATIONS = ("STEP", "LINEAR", "CUBICSPLINE")


def element_bytes(component_type: int, kind: str) -> int:
    """Bytes of one element of an accessor (components × component size)."""
    return np.dtype(COMPONENT_DTYPES[component_type]).itemsize * COMPONENTS[kind]


class _Checker:
    def __init__(self, doc: pygltflib.GLTF2, path: Path, blob_bytes: int | None) -> None:
        self.doc, self.path, self.blob_bytes = doc, path, blob_bytes

    def fail(self, where: str, message: str) -> PlannerError:
        return PlannerError(f"{self.path}: {where}: {message}")

    def integer(self, value: Any, where: str, lo: int, hi: int | None = None,
                default: int | None = None) -> int:
        """``value`` as an int in ``[lo, hi]``; ``default`` when it is absent."""
        if value is None and default is not None:
            return default
        if not isinstance(value, int) or isinstance(value, bool):
            raise self.fail(where, f"{_shown(value)} is not an integer")
        if value < lo or (hi is not None and value > hi):
            bound = f"at least {lo}" if hi is None else f"{lo} to {hi}"
            raise self.fail(where, f"{value} must be {bound}")
        return value

    def index(self, value: Any, where: str, items: list, kind: str) -> int:
        if not isinstance(value, int) or isinstance(value, bool):
            raise self.fail(where, f"{_shown(value)} is not an index")
        if not 0 <= value < len(items):
            raise self.fail(where, f"{value} names no {kind} (the file has {len(items)})")
        return value

    def numbers(self, value: Any, where: str, sizes: tuple[int, ...]) -> None:
        """``value`` absent or a list of finite numbers of one of the ``sizes``."""
        if value is None or (isinstance(value, list) and not value and 0 in sizes):
            return
        if not isinstance(value, list) or len(value) not in sizes:
            raise self.fail(where, f"{_shown(value)} is not a list of "
                            f"{' or '.join(str(s) for s in sizes if s)} numbers")
        for k, x in enumerate(value):
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                raise self.fail(f"{where}[{k}]", f"{_shown(x)} is not a finite number")

    # -- buffers -----------------------------------------------------------------------------

    def buffers(self) -> list[int]:
        lengths = []
        for i, buf in enumerate(self.doc.buffers):
            where = f"buffers[{i}]"
            n = self.integer(buf.byteLength, f"{where}.byteLength", 1)
            if n > MAX_BUFFER_BYTES:
                raise self.fail(f"{where}.byteLength", f"{n} bytes, more than the limit of "
                                f"{MAX_BUFFER_BYTES}")
            uri = buf.uri
            if uri is None:
                if i != 0 or self.blob_bytes is None:
                    raise self.fail(where, "has no uri and is not the binary chunk of a .glb")
                if self.blob_bytes < n:
                    raise self.fail(f"{where}.byteLength", f"{n} bytes, but the .glb's binary "
                                    f"chunk holds {self.blob_bytes}")
            elif not isinstance(uri, str):
                raise self.fail(f"{where}.uri", f"{_shown(uri)} is not a string")
            elif uri.startswith("data:"):
                head, comma, body = uri.partition(",")
                if not comma or not head.endswith(";base64"):
                    raise self.fail(f"{where}.uri", "a data: URI that is not base64")
                if len(body) * 3 // 4 < n - 2:
                    raise self.fail(f"{where}.uri", f"its data: URI holds about "
                                    f"{len(body) * 3 // 4} bytes, fewer than its byteLength {n}")
            else:
                resolve_inside(self.path.parent, uri, f"{self.path}: {where}.uri")
            lengths.append(n)
        return lengths

    def buffer_views(self, buffer_bytes: list[int]) -> None:
        for i, view in enumerate(self.doc.bufferViews):
            where = f"bufferViews[{i}]"
            b = self.index(view.buffer, f"{where}.buffer", self.doc.buffers, "buffer")
            offset = self.integer(view.byteOffset, f"{where}.byteOffset", 0, default=0)
            length = self.integer(view.byteLength, f"{where}.byteLength", 1)
            if offset + length > buffer_bytes[b]:
                raise self.fail(where, f"byteOffset {offset} + byteLength {length} = "
                                f"{offset + length} reaches beyond buffers[{b}]'s "
                                f"{buffer_bytes[b]} bytes")
            if view.byteStride is not None:
                stride = self.integer(view.byteStride, f"{where}.byteStride", 4, MAX_BYTE_STRIDE)
                if stride % 4:
                    raise self.fail(f"{where}.byteStride", f"{stride} is not a multiple of 4 "
                                    "(glTF 2.0 §5.11)")

    # -- accessors ---------------------------------------------------------------------------

    def view_range(self, view_index: Any, where: str, offset: int, count: int, stride: int,
                   item: int) -> None:
        """That ``count`` items of ``item`` bytes every ``stride`` from ``offset`` lie in
        the buffer view."""
        v = self.index(view_index, f"{where}.bufferView", self.doc.bufferViews, "buffer view")
        length = self.doc.bufferViews[v].byteLength
        need = offset + stride * (count - 1) + item
        if need > length:
            raise self.fail(where, f"{count} elements of {item} bytes every {stride} bytes "
                            f"from byteOffset {offset} need {need} bytes, more than "
                            f"bufferViews[{v}]'s byteLength {length}")

    def accessors(self) -> None:
        for i, acc in enumerate(self.doc.accessors):
            where = f"accessors[{i}]"
            ct, kind = acc.componentType, acc.type
            if isinstance(ct, bool) or ct not in COMPONENT_DTYPES:
                raise self.fail(f"{where}.componentType", f"{_shown(ct)} is not a glTF 2.0 "
                                "component type (5120, 5121, 5122, 5123, 5125, 5126)")
            if not isinstance(kind, str) or kind not in COMPONENTS:
                raise self.fail(f"{where}.type", f"{_shown(kind)} is not a glTF type "
                                f"({', '.join(COMPONENTS)})")
            if kind.startswith("MAT") and ct not in (5125, 5126):
                raise self.fail(where, f"a {kind} of {COMPONENT_DTYPES[ct][1:]} components (its "
                                "columns padded to 4 bytes) is not read")
            n = COMPONENTS[kind]
            count = self.integer(acc.count, f"{where}.count", 1)
            if count * n > MAX_ACCESSOR_VALUES:
                raise self.fail(f"{where}.count", f"{count} × {n} components is more than "
                                f"the limit of {MAX_ACCESSOR_VALUES} values")
            size = element_bytes(ct, kind) // n
            offset = self.integer(acc.byteOffset, f"{where}.byteOffset", 0, default=0)
            if offset % size:
                raise self.fail(f"{where}.byteOffset", f"{offset} is not a multiple of the "
                                f"component size {size}")
            if not isinstance(acc.normalized, bool) and acc.normalized is not None:
                raise self.fail(f"{where}.normalized", f"{_shown(acc.normalized)} is not "
                                "true or false")
            if acc.normalized and ct in (5125, 5126):
                raise self.fail(f"{where}.normalized", "true for a float or unsigned int "
                                "accessor (glTF 2.0 §3.6.2.2 forbids it)")
            self.numbers(acc.min, f"{where}.min", (0, n))
            self.numbers(acc.max, f"{where}.max", (0, n))
            item = element_bytes(ct, kind)
            if acc.bufferView is not None:
                v = self.index(acc.bufferView, f"{where}.bufferView", self.doc.bufferViews,
                               "buffer view")
                stride = self.doc.bufferViews[v].byteStride or item
                if stride < item:
                    raise self.fail(f"bufferViews[{v}].byteStride", f"{stride} bytes is less "
                                    f"than {where}'s element of {item} bytes")
                if stride % size:
                    raise self.fail(f"bufferViews[{v}].byteStride", f"{stride} is not a "
                                    f"multiple of {where}'s component size {size}")
                self.view_range(v, where, offset, count, stride, item)
            if acc.sparse is not None:
                self.sparse(acc.sparse, where, count, item)

    def sparse(self, sp: Any, where: str, count: int, item: int) -> None:
        where = f"{where}.sparse"
        n = self.integer(getattr(sp, "count", None), f"{where}.count", 1, count)
        for part in ("indices", "values"):
            p = getattr(sp, part, None)
            if p is None or isinstance(p, (dict, list, str, int, float)):
                raise self.fail(f"{where}.{part}", "is missing (a sparse accessor needs its "
                                "indices and values)")
            if getattr(p, "bufferView", None) is None:
                raise self.fail(f"{where}.{part}.bufferView", "is missing")
            offset = self.integer(p.byteOffset, f"{where}.{part}.byteOffset", 0, default=0)
            if part == "indices":
                ct = p.componentType
                if isinstance(ct, bool) or ct not in _SPARSE_INDEX_TYPES:
                    raise self.fail(f"{where}.indices.componentType", f"{_shown(ct)} is not "
                                    "an unsigned byte, short or int (5121, 5123, 5125)")
                size = element_bytes(ct, "SCALAR")
            else:
                size = item
            self.view_range(p.bufferView, f"{where}.{part}", offset, n, size, size)
            if self.doc.bufferViews[p.bufferView].byteStride is not None:
                raise self.fail(f"{where}.{part}.bufferView", "has a byteStride (sparse data "
                                "is tightly packed, glTF 2.0 §3.6.2.3)")

    # -- nodes and animations ------------------------------------------------------------------

    def nodes(self) -> None:
        nodes = self.doc.nodes
        parent: dict[int, int] = {}
        for i, node in enumerate(nodes):
            where = f"nodes[{i}]"
            if node.name is not None and not isinstance(node.name, str):
                raise self.fail(f"{where}.name", f"{_shown(node.name)} is not a string")
            self.numbers(node.translation, f"{where}.translation", (3,))
            self.numbers(node.rotation, f"{where}.rotation", (4,))
            self.numbers(node.scale, f"{where}.scale", (3,))
            self.numbers(node.matrix, f"{where}.matrix", (16,))
            if node.rotation is not None and math.hypot(*node.rotation) < 1e-6:
                raise self.fail(f"{where}.rotation", f"{node.rotation} is not a rotation")
            children = node.children or []
            if not isinstance(children, list):
                raise self.fail(f"{where}.children", f"{_shown(children)} is not a list")
            for k, c in enumerate(children):
                c = self.index(c, f"{where}.children[{k}]", nodes, "node")
                if c in parent or c == i:
                    raise self.fail(f"{where}.children[{k}]", f"node {c} already has the parent "
                                    f"{parent.get(c, i)}: the nodes are not a tree")
                parent[c] = i
        # Every node reaches a root by following parents (iteratively: a chain may be long);
        # one that does not is on a cycle.
        done: set[int] = set()
        for i in range(len(nodes)):
            seen: list[int] = []
            at = i
            while at in parent and at not in done:
                seen.append(at)
                at = parent[at]
                if len(seen) > len(nodes):
                    raise self.fail(f"nodes[{i}]", "is its own ancestor: the node children "
                                    "form a cycle")
            done.update(seen)

    def animations(self) -> None:
        for a, anim in enumerate(self.doc.animations):
            samplers = anim.samplers or []
            for s, sampler in enumerate(samplers):
                where = f"animations[{a}].samplers[{s}]"
                t = self.index(sampler.input, f"{where}.input", self.doc.accessors, "accessor")
                self.index(sampler.output, f"{where}.output", self.doc.accessors, "accessor")
                if sampler.interpolation is not None and \
                        sampler.interpolation not in _INTERPOLATIONS:
                    raise self.fail(f"{where}.interpolation", f"{_shown(sampler.interpolation)} "
                                    f"is not one of {', '.join(_INTERPOLATIONS)}")
                times = self.doc.accessors[t]
                if (times.componentType, times.type) != (5126, "SCALAR"):
                    raise self.fail(f"{where}.input", f"accessors[{t}] is {times.type} of "
                                    f"component type {times.componentType}, not the float "
                                    "SCALAR key times (glTF 2.0 §3.11)")
            for c, ch in enumerate(anim.channels or []):
                where = f"animations[{a}].channels[{c}]"
                s = self.index(ch.sampler, f"{where}.sampler", samplers, "sampler")
                target = ch.target
                if target is None or isinstance(target, (dict, list, str, int, float)):
                    raise self.fail(f"{where}.target", "is missing")
                if target.node is not None:
                    self.index(target.node, f"{where}.target.node", self.doc.nodes, "node")
                if target.path not in (*_PATH_WIDTH, "weights"):
                    raise self.fail(f"{where}.target.path", f"{_shown(target.path)} is not "
                                    "translation, rotation, scale or weights")
                if target.path in _PATH_WIDTH:
                    self.channel_counts(where, samplers[s], f"animations[{a}].samplers[{s}]",
                                        _PATH_WIDTH[target.path])

    def channel_counts(self, where: str, sampler: Any, name: str, width: int) -> None:
        keys = self.doc.accessors[sampler.input].count
        out = self.doc.accessors[sampler.output]
        per_key = 3 if sampler.interpolation == "CUBICSPLINE" else 1
        if COMPONENTS[out.type] != width:
            raise self.fail(f"{name}.output", f"accessors[{sampler.output}] has "
                            f"{COMPONENTS[out.type]} components, {where} needs {width}")
        if out.count != per_key * keys:
            raise self.fail(name, f"{keys} key times (accessors[{sampler.input}]) but "
                            f"{out.count} output values (accessors[{sampler.output}]); "
                            f"{sampler.interpolation or 'LINEAR'} needs {per_key} per key")


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def check_document(doc: pygltflib.GLTF2, path: Path, blob_bytes: int | None) -> None:
    """Check a parsed document's structure before any accessor is read.

    Args:
        doc: the document pygltflib parsed.
        path: its file (messages name it; external buffers are relative to its folder).
        blob_bytes: the length of a ``.glb``'s binary chunk (bytes), ``None`` for none.

    Raises:
        PlannerError: the first element that breaks a rule or a limit, in one line naming the
            file, the element, its value and the rule.
    """
    checker = _Checker(doc, path, blob_bytes)
    for name in ("buffers", "bufferViews", "accessors", "nodes", "animations"):
        items = getattr(doc, name)
        if not isinstance(items, list):
            raise checker.fail(name, f"{_shown(items)} is not a list")
    lengths = checker.buffers()
    checker.buffer_views(lengths)
    checker.accessors()
    checker.nodes()
    checker.animations()

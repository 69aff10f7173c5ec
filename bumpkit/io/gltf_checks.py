"""Structural checks of a glTF 2.0 document before anything is read through it.

A glTF file is a table of indices and byte ranges: accessors point into buffer
views, views into buffers, primitives at accessors and materials, and so on. A
hostile or broken file can make any of these point anywhere, so every index bumpkit
follows and every number that sizes a read is checked here against the bounds of
the glTF 2.0 JSON schema and the spec's validity rules (glTF 2.0, section 5 and
3.6 "Binary Data Storage") before a byte is read or an array allocated:

- indices are JSON integers (not ``"0"``, ``1.5`` or ``true``) that exist (``>= 0``
  and below the length of the array they index);
- ``byteOffset >= 0``; ``byteLength >= 1``; ``byteStride`` in 4..252, a multiple of 4
  and at least the element size; ``count >= 1``; an accessor's start in its buffer
  aligned to its component size (the writer's repacking keeps views 4-byte aligned);
- an accessor's last element, ``byteOffset + stride * (count - 1) + element size``,
  lies within its view, and the view within its buffer (sparse indices and values too);
- accessors without a buffer view (all zeros) hold at most :data:`MAX_ZERO_ELEMENTS`;
- a primitive's attributes and morph targets have POSITION's count and the formats
  the spec requires (POSITION VEC3, TANGENT VEC4, ...), its indices are unsigned SCALAR;
- the references of the extensions the writer keeps (texture infos in material
  extensions, texture image sources, material variants, GPU instancing) exist too.

The JSON itself is parsed strictly (:func:`parse_json`): no NaN/Infinity, no numbers
that overflow to infinity, at most :data:`MAX_JSON_DEPTH` levels of nesting.

Checks work on the parsed JSON (dicts) and on pygltflib's objects alike.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError

#: componentType -> numpy dtype (glTF 2.0, 3.6.2.2; little-endian).
COMPONENT_DTYPES = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32,
                    5126: np.float32}
#: accessor type -> number of components.
TYPE_COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
#: componentTypes allowed for indices (primitive indices and sparse indices).
INDEX_COMPONENTS = (5121, 5123, 5125)

#: Deepest JSON nesting accepted (a glTF document needs about 8; ``extras`` get the rest).
MAX_JSON_DEPTH = 100
#: Most elements an accessor without a buffer view (implicitly all zeros) may hold:
#: its size is not bounded by the file, so it is bounded here (2**24, e.g. 192 MiB of VEC3 floats).
MAX_ZERO_ELEMENTS = 1 << 24

_VEC3_TARGETS = ("POSITION", "NORMAL", "TANGENT")
#: Accessor types the spec requires for the standard attributes (glTF 2.0, 3.7.2.1).
_ATTRIBUTE_TYPES = {"POSITION": ("VEC3",), "NORMAL": ("VEC3",), "TANGENT": ("VEC4",),
                    "TEXCOORD": ("VEC2",), "COLOR": ("VEC3", "VEC4"), "JOINTS": ("VEC4",),
                    "WEIGHTS": ("VEC4",)}


# --------------------------------------------------------------------------- JSON

def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(f"number {text} overflows")
    return value


def _no_constant(name: str):
    raise ValueError(f"{name} is not a JSON number")


def parse_json(text: bytes, where: str) -> dict:
    """The glTF JSON object in ``text``, parsed strictly.

    Raises InputError for invalid UTF-8 or JSON, NaN/Infinity (which Python's json
    accepts and JSON does not), numbers overflowing a double, nesting deeper than
    :data:`MAX_JSON_DEPTH`, or a top level that is not an object with an ``asset``.
    """
    try:
        parsed = json.loads(text.decode("utf-8"), parse_float=_finite_float, parse_constant=_no_constant)
    except RecursionError:
        raise InputError(f"{where}: not valid glTF JSON (nested more than {MAX_JSON_DEPTH} levels deep)") from None
    except (ValueError, UnicodeDecodeError) as exc:
        raise InputError(f"{where}: not valid glTF JSON ({exc})") from None
    stack = [(parsed, 1)]
    while stack:  # iterative: the depth limit must not itself need deep recursion
        value, depth = stack.pop()
        if depth > MAX_JSON_DEPTH:
            raise InputError(f"{where}: not valid glTF JSON (nested more than {MAX_JSON_DEPTH} levels deep)")
        children = value.values() if isinstance(value, dict) else value if isinstance(value, list) else ()
        stack.extend((child, depth + 1) for child in children if isinstance(child, (dict, list)))
    if not isinstance(parsed, dict):
        raise InputError(f"{where}: not valid glTF JSON (the top level is not an object)")
    if not isinstance(parsed.get("asset"), dict):
        raise InputError(f"{where}: not valid glTF (no 'asset' object)")
    if not isinstance(parsed["asset"].get("version"), str):
        raise InputError(f"{where}: not valid glTF (asset.version is not a string)")
    return parsed


# --------------------------------------------------------------------------- helpers

def _get(obj, key):
    """``obj[key]`` of a JSON dict or the attribute of a pygltflib object (None if absent)."""
    return obj.get(key) if isinstance(obj, dict) else getattr(obj, key, None)


def _is_int(value) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


class _Checker:
    def __init__(self, gltf: dict, where: str):
        self.gltf, self.where = gltf, where
        self._arrays: dict[str, list] = {}  # each top-level array checked once: an index is then O(1)

    def fail(self, pointer: str, problem: str):
        raise InputError(f"{self.where}: {pointer} {problem}")

    def array(self, name: str) -> list:
        if name in self._arrays:
            return self._arrays[name]
        value = self.gltf.get(name)
        if value is None:
            value = []
        elif not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            self.fail(name, "must be an array of objects")
        self._arrays[name] = value
        return value

    def obj(self, parent: dict, key: str, pointer: str) -> dict | None:
        value = parent.get(key)
        if value is not None and not isinstance(value, dict):
            self.fail(f"{pointer}.{key}", "must be an object")
        return value

    def integer(self, parent: dict, key: str, pointer: str, lo: int = 0, hi: int | None = None,
                required: bool = False):
        value = parent.get(key)
        if value is None:
            if required:
                self.fail(pointer, f"has no {key}")
            return None
        if not _is_int(value) or value < lo or (hi is not None and value > hi):
            bound = f">= {lo}" if hi is None else f"in {lo}..{hi}"
            self.fail(f"{pointer}.{key}", f"must be an integer {bound} (got {json.dumps(value, allow_nan=False)})")
        return int(value)

    def ref(self, parent: dict, key: str, pointer: str, target: str, required: bool = False):
        value = parent.get(key)
        if value is None:
            if required:
                self.fail(pointer, f"has no {key}")
            return None
        return self.index(value, f"{pointer}.{key}", target)

    def index(self, value, pointer: str, target: str) -> int:
        n = len(self.array(target))
        if not _is_int(value):
            self.fail(pointer, f"must be an integer index into {target} (got {json.dumps(value, allow_nan=False)})")
        if not 0 <= value < n:
            self.fail(pointer, f"points at {target}[{value}], which does not exist ({n} in the file)")
        return int(value)

    def refs(self, parent: dict, key: str, pointer: str, target: str, nonempty: bool = False) -> list[int]:
        value = parent.get(key)
        if value is None:
            if nonempty:
                self.fail(pointer, f"has no {key}")
            return []
        if not isinstance(value, list) or (nonempty and not value):
            self.fail(f"{pointer}.{key}", "must be a non-empty array of indices" if nonempty
                      else "must be an array of indices")
        return [self.index(v, f"{pointer}.{key}[{i}]", target) for i, v in enumerate(value)]

    def numbers(self, parent: dict, key: str, pointer: str, length: int | None = None):
        value = parent.get(key)
        if value is None:
            return
        if (not isinstance(value, list) or not all(_is_number(v) for v in value)
                or (length is not None and len(value) != length)):
            what = f"an array of {length} numbers" if length else "an array of numbers"
            self.fail(f"{pointer}.{key}", f"must be {what}")

    def number(self, parent: dict, key: str, pointer: str):
        value = parent.get(key)
        if value is not None and not _is_number(value):
            self.fail(f"{pointer}.{key}", f"must be a number (got {json.dumps(value, allow_nan=False)})")

    def string(self, parent: dict, key: str, pointer: str, choices=None, required: bool = False):
        value = parent.get(key)
        if value is None:
            if required:
                self.fail(pointer, f"has no {key}")
            return None
        if not isinstance(value, str) or (choices is not None and value not in choices):
            allowed = f" ({', '.join(choices)})" if choices else ""
            self.fail(f"{pointer}.{key}", f"must be a string{allowed} (got {json.dumps(value, allow_nan=False)[:40]})")
        return value

    def boolean(self, parent: dict, key: str, pointer: str):
        value = parent.get(key)
        if value is not None and not isinstance(value, bool):
            self.fail(f"{pointer}.{key}", f"must be true or false (got {json.dumps(value, allow_nan=False)[:40]})")


# --------------------------------------------------------------------------- layout

@dataclass(frozen=True)
class AccessorLayout:
    """Where an accessor's elements are, all bounds checked.

    ``view`` None means all zeros. Offsets are relative to the start of the view;
    element ``i`` occupies bytes ``offset + i * stride`` to ``+ dtype.itemsize * ncomp``.
    ``sparse`` is None or ``(count, indices view, offset, index dtype, values view, offset)``.
    """

    dtype: np.dtype
    ncomp: int
    count: int
    view: int | None
    offset: int
    stride: int
    sparse: tuple | None = None


def _span_problem(offset: int, stride: int, count: int, elem: int, length: int) -> str | None:
    end = offset + stride * (count - 1) + elem
    if end > length:
        return f"reads bytes {offset}..{end} of a {length}-byte buffer view"
    return None


def accessor_layout(accessors, views, index: int, where: str) -> AccessorLayout:
    """The checked :class:`AccessorLayout` of ``accessors[index]``.

    ``accessors`` and ``views`` are the document's lists (JSON dicts or pygltflib
    objects); each view's ``byteOffset + byteLength`` must already be known to lie
    within its buffer (:func:`check_document` checks that).
    """
    def fail(problem: str):
        raise InputError(f"{where}: accessors[{index}]{problem}")

    if not _is_int(index) or not 0 <= index < len(accessors or []):
        raise InputError(f"{where}: accessor {index!r} does not exist ({len(accessors or [])} in the file)")
    acc = accessors[index]
    ctype, atype, count = _get(acc, "componentType"), _get(acc, "type"), _get(acc, "count")
    if not _is_int(ctype) or int(ctype) not in COMPONENT_DTYPES:
        fail(f".componentType is invalid ({ctype!r})")
    if not isinstance(atype, str) or atype not in TYPE_COMPONENTS:
        fail(f".type is invalid ({atype!r})")
    if not _is_int(count) or count < 1:
        fail(f".count must be an integer >= 1 (got {count!r})")
    dtype = np.dtype(COMPONENT_DTYPES[int(ctype)]).newbyteorder("<")
    ncomp, count = TYPE_COMPONENTS[atype], int(count)
    elem = dtype.itemsize * ncomp
    offset = _get(acc, "byteOffset") or 0
    if not _is_int(offset) or offset < 0 or offset % dtype.itemsize:
        fail(f".byteOffset must be an integer >= 0 and a multiple of {dtype.itemsize} (got {offset!r})")
    view_index = _get(acc, "bufferView")
    stride = elem
    if view_index is None:
        if offset:
            fail(" has a byteOffset but no bufferView")
        if count > MAX_ZERO_ELEMENTS:
            fail(f" has no bufferView and count {count}: more than the {MAX_ZERO_ELEMENTS} zero elements "
                 "bumpkit creates for an accessor without data")
    else:
        view = _view(views, view_index, f"accessors[{index}].bufferView", where)
        if ((_get(view, "byteOffset") or 0) + offset) % dtype.itemsize:
            fail(f" starts at byte {(_get(view, 'byteOffset') or 0) + offset} of its buffer, not a multiple of "
                 f"its component size {dtype.itemsize}")
        given = _get(view, "byteStride")
        if given is not None:
            if given < elem:
                fail(f" elements are {elem} bytes but bufferViews[{view_index}].byteStride is {given}")
            stride = int(given)
        problem = _span_problem(offset, stride, count, elem, int(_get(view, "byteLength")))
        if problem:
            fail(f" {problem}")
    sparse = _get(acc, "sparse")
    sparse_layout = None
    if sparse is not None:
        scount = _get(sparse, "count")
        if not _is_int(scount) or not 1 <= scount <= count:
            fail(f".sparse.count must be an integer in 1..{count} (got {scount!r})")
        scount = int(scount)
        parts = []
        for name, part_elem in (("indices", None), ("values", elem)):
            part = _get(sparse, name)
            if part is None:
                fail(f".sparse has no {name}")
            pview = _get(part, "bufferView")
            if pview is None:
                fail(f".sparse.{name} has no bufferView")
            view = _view(views, pview, f"accessors[{index}].sparse.{name}.bufferView", where)
            if part_elem is None:
                ictype = _get(part, "componentType")
                if not _is_int(ictype) or int(ictype) not in INDEX_COMPONENTS:
                    fail(f".sparse.indices.componentType must be one of {', '.join(map(str, INDEX_COMPONENTS))} "
                         f"(got {ictype!r})")
                idx_dtype = np.dtype(COMPONENT_DTYPES[int(ictype)]).newbyteorder("<")
                part_elem = idx_dtype.itemsize
            poffset = _get(part, "byteOffset") or 0
            if not _is_int(poffset) or poffset < 0:
                fail(f".sparse.{name}.byteOffset must be an integer >= 0 (got {poffset!r})")
            size = part_elem if name == "indices" else dtype.itemsize
            if ((_get(view, "byteOffset") or 0) + poffset) % size:
                fail(f".sparse.{name} starts at byte {(_get(view, 'byteOffset') or 0) + poffset} of its buffer, "
                     f"not a multiple of its component size {size}")
            problem = _span_problem(int(poffset), part_elem, scount, part_elem, int(_get(view, "byteLength")))
            if problem:
                fail(f".sparse.{name} {problem}")
            parts.append((int(pview), int(poffset)))
        sparse_layout = (scount, parts[0][0], parts[0][1], idx_dtype, parts[1][0], parts[1][1])
    return AccessorLayout(dtype, ncomp, count, None if view_index is None else int(view_index), int(offset),
                          stride, sparse_layout)


def _view(views, view_index, pointer: str, where: str):
    if not _is_int(view_index) or not 0 <= view_index < len(views or []):
        raise InputError(f"{where}: {pointer} points at buffer view {view_index!r}, which does not exist")
    view = views[view_index]
    length, stride, start = _get(view, "byteLength"), _get(view, "byteStride"), _get(view, "byteOffset") or 0
    if not _is_int(start) or start < 0:
        raise InputError(f"{where}: bufferViews[{view_index}].byteOffset must be an integer >= 0 (got {start!r})")
    if not _is_int(length) or length < 1:
        raise InputError(f"{where}: bufferViews[{view_index}].byteLength must be an integer >= 1 "
                         f"(got {length!r})")
    if stride is not None and (not _is_int(stride) or not 4 <= stride <= 252 or stride % 4):
        raise InputError(f"{where}: bufferViews[{view_index}].byteStride must be a multiple of 4 in 4..252 "
                         f"(got {stride!r})")
    return view


# --------------------------------------------------------------------------- the document

def check_document(gltf: dict, where: str) -> None:
    """Check every index and byte range of a parsed glTF document (see the module doc).

    Raises
    ------
    InputError
        Naming the file and the JSON property, e.g. ``FILE: accessors[2].count must be
        an integer >= 1 (got -1)``.
    """
    c = _Checker(gltf, where)
    for key in ("extensionsUsed", "extensionsRequired"):
        value = gltf.get(key)
        if value is not None and (not isinstance(value, list) or not all(isinstance(v, str) for v in value)):
            c.fail(key, "must be an array of strings")
    for name in ("scenes", "nodes", "meshes", "accessors", "bufferViews", "buffers", "materials", "textures",
                 "images", "samplers", "skins", "animations", "cameras"):
        c.array(name)
    c.ref(gltf, "scene", "glTF", "scenes")
    for i, scene in enumerate(c.array("scenes")):
        c.refs(scene, "nodes", f"scenes[{i}]", "nodes")
    parents: dict[int, int] = {}
    for i, node in enumerate(c.array("nodes")):
        ptr = f"nodes[{i}]"
        for k, child in enumerate(c.refs(node, "children", ptr, "nodes")):
            if child in parents:
                c.fail(f"{ptr}.children[{k}]", f"is node {child}, already a child of nodes[{parents[child]}]")
            parents[child] = i
        for key, target in (("mesh", "meshes"), ("skin", "skins"), ("camera", "cameras")):
            c.ref(node, key, ptr, target)
        for key, n in (("matrix", 16), ("translation", 3), ("rotation", 4), ("scale", 3), ("weights", None)):
            c.numbers(node, key, ptr, n)
        inst = (c.obj(node, "extensions", ptr) or {}).get("EXT_mesh_gpu_instancing")
        if isinstance(inst, dict):
            for name, value in (c.obj(inst, "attributes", f"{ptr}.extensions.EXT_mesh_gpu_instancing") or {}).items():
                c.index(value, f"{ptr}.extensions.EXT_mesh_gpu_instancing.attributes.{name}", "accessors")
    _check_no_cycles(c, parents)

    for i, buf in enumerate(c.array("buffers")):
        c.integer(buf, "byteLength", f"buffers[{i}]", lo=1, required=True)
        c.string(buf, "uri", f"buffers[{i}]")
    buffers = c.array("buffers")
    for i, view in enumerate(c.array("bufferViews")):
        ptr = f"bufferViews[{i}]"
        b = c.ref(view, "buffer", ptr, "buffers", required=True)
        start = c.integer(view, "byteOffset", ptr) or 0
        length = c.integer(view, "byteLength", ptr, lo=1, required=True)
        c.integer(view, "byteStride", ptr, lo=4, hi=252)
        if (view.get("byteStride") or 0) % 4:
            c.fail(f"{ptr}.byteStride", f"must be a multiple of 4 (got {view['byteStride']})")
        c.integer(view, "target", ptr)
        if start + length > buffers[b]["byteLength"]:
            c.fail(ptr, f"spans bytes {start}..{start + length} of buffers[{b}], which has "
                        f"{buffers[b]['byteLength']}")
    accessors, views = c.array("accessors"), c.array("bufferViews")
    for i, acc in enumerate(accessors):
        ptr = f"accessors[{i}]"
        c.ref(acc, "bufferView", ptr, "bufferViews")
        c.boolean(acc, "normalized", ptr)
        c.numbers(acc, "min", ptr)
        c.numbers(acc, "max", ptr)
        c.obj(acc, "sparse", ptr)
        for part in ("indices", "values"):
            if isinstance(acc.get("sparse"), dict):
                c.obj(acc["sparse"], part, f"{ptr}.sparse")
        accessor_layout(accessors, views, i, where)

    for i, mesh in enumerate(c.array("meshes")):
        prims = mesh.get("primitives")
        if not isinstance(prims, list) or not prims or not all(isinstance(p, dict) for p in prims):
            c.fail(f"meshes[{i}].primitives", "must be a non-empty array of objects")
        c.numbers(mesh, "weights", f"meshes[{i}]")
        for j, prim in enumerate(prims):
            _check_primitive(c, prim, f"meshes[{i}].primitives[{j}]", accessors)

    for i, image in enumerate(c.array("images")):
        ptr = f"images[{i}]"
        c.string(image, "uri", ptr)
        c.string(image, "mimeType", ptr)
        has_view = c.ref(image, "bufferView", ptr, "bufferViews") is not None
        if has_view == (image.get("uri") is not None):
            c.fail(ptr, "must have either a uri or a bufferView")
        if has_view and image.get("mimeType") is None:
            c.fail(ptr, "has a bufferView but no mimeType")
    for i, sampler in enumerate(c.array("samplers")):
        for key in ("magFilter", "minFilter", "wrapS", "wrapT"):
            c.integer(sampler, key, f"samplers[{i}]")
    for i, tex in enumerate(c.array("textures")):
        c.ref(tex, "source", f"textures[{i}]", "images")
        c.ref(tex, "sampler", f"textures[{i}]", "samplers")
        for name, ext in (c.obj(tex, "extensions", f"textures[{i}]") or {}).items():
            if isinstance(ext, dict):  # KHR_texture_basisu, EXT_texture_webp, ...: another image
                c.ref(ext, "source", f"textures[{i}].extensions.{name}", "images")
    for i, mat in enumerate(c.array("materials")):
        _check_material(c, mat, f"materials[{i}]")
    for i, skin in enumerate(c.array("skins")):
        ptr = f"skins[{i}]"
        c.ref(skin, "inverseBindMatrices", ptr, "accessors")
        c.ref(skin, "skeleton", ptr, "nodes")
        c.refs(skin, "joints", ptr, "nodes", nonempty=True)
    for i, anim in enumerate(c.array("animations")):
        ptr = f"animations[{i}]"
        samplers = anim.get("samplers")
        channels = anim.get("channels")
        for key, value in (("samplers", samplers), ("channels", channels)):
            if not isinstance(value, list) or not value or not all(isinstance(v, dict) for v in value):
                c.fail(f"{ptr}.{key}", "must be a non-empty array of objects")
        for j, s in enumerate(samplers):
            c.ref(s, "input", f"{ptr}.samplers[{j}]", "accessors", required=True)
            c.ref(s, "output", f"{ptr}.samplers[{j}]", "accessors", required=True)
            c.string(s, "interpolation", f"{ptr}.samplers[{j}]")
        for j, ch in enumerate(channels):
            cptr = f"{ptr}.channels[{j}]"
            c.integer(ch, "sampler", cptr, hi=len(samplers) - 1, required=True)
            target = c.obj(ch, "target", cptr)
            if target is None:
                c.fail(cptr, "has no target")
            c.ref(target, "node", f"{cptr}.target", "nodes")
            c.string(target, "path", f"{cptr}.target", required=True)


def _check_no_cycles(c: _Checker, parents: dict[int, int]) -> None:
    """Each node has at most one parent (checked by the caller); none is its own ancestor."""
    done: set[int] = set()
    for start in parents:
        chain, node = set(), start
        while node in parents and node not in done:  # each step climbs one parent
            if node in chain:
                c.fail(f"nodes[{node}]", "is its own ancestor (the node hierarchy has a cycle)")
            chain.add(node)
            node = parents[node]
        done |= chain


def _check_primitive(c: _Checker, prim: dict, ptr: str, accessors: list) -> None:
    attributes = c.obj(prim, "attributes", ptr)
    if not attributes:
        c.fail(ptr, "has no attributes")
    counts = {}
    for name, value in attributes.items():
        counts[name] = accessors[c.index(value, f"{ptr}.attributes.{name}", "accessors")]
    indices = c.ref(prim, "indices", ptr, "accessors")
    c.ref(prim, "material", ptr, "materials")
    variants = (c.obj(prim, "extensions", ptr) or {}).get("KHR_materials_variants")
    if isinstance(variants, dict):
        for k, mapping in enumerate(variants.get("mappings") or []):
            if isinstance(mapping, dict):
                c.ref(mapping, "material", f"{ptr}.extensions.KHR_materials_variants.mappings[{k}]", "materials",
                      required=True)
    c.integer(prim, "mode", ptr, hi=6)
    targets = prim.get("targets")
    if targets is not None and (not isinstance(targets, list) or not all(isinstance(t, dict) for t in targets)):
        c.fail(f"{ptr}.targets", "must be an array of objects")
    position = counts.get("POSITION")
    n = position["count"] if position is not None else None
    for name, acc in counts.items():
        allowed = _ATTRIBUTE_TYPES.get(name.split("_")[0] if not name.startswith("_") else "")
        if name.split("_")[0] in ("TEXCOORD", "COLOR", "JOINTS", "WEIGHTS") and not name[-1:].isdigit():
            allowed = None  # e.g. a custom "COLOR" without a set index: not a standard attribute
        if allowed and acc["type"] not in allowed:
            c.fail(f"{ptr}.attributes.{name}", f"must be a {' or '.join(allowed)} accessor (got {acc['type']})")
        if n is not None and acc["count"] != n:
            c.fail(f"{ptr}.attributes.{name}", f"has {acc['count']} elements but POSITION has {n}")
    for k, target in enumerate(targets or []):
        for name, value in target.items():
            acc = accessors[c.index(value, f"{ptr}.targets[{k}].{name}", "accessors")]
            if name in _VEC3_TARGETS and acc["type"] != "VEC3":
                c.fail(f"{ptr}.targets[{k}].{name}", f"must be a VEC3 accessor (got {acc['type']})")
            if n is not None and acc["count"] != n:
                c.fail(f"{ptr}.targets[{k}].{name}", f"has {acc['count']} elements but POSITION has {n}")
    if indices is not None:
        acc = accessors[indices]
        if acc["type"] != "SCALAR" or acc["componentType"] not in INDEX_COMPONENTS:
            c.fail(f"{ptr}.indices", "must be a SCALAR accessor of unsigned bytes, shorts or ints")


def _check_material(c: _Checker, mat: dict, ptr: str) -> None:
    pbr = c.obj(mat, "pbrMetallicRoughness", ptr)
    infos = [(mat, "normalTexture", ptr), (mat, "occlusionTexture", ptr), (mat, "emissiveTexture", ptr)]
    if pbr is not None:
        pptr = f"{ptr}.pbrMetallicRoughness"
        c.numbers(pbr, "baseColorFactor", pptr, 4)
        c.number(pbr, "metallicFactor", pptr)
        c.number(pbr, "roughnessFactor", pptr)
        infos += [(pbr, "baseColorTexture", pptr), (pbr, "metallicRoughnessTexture", pptr)]
    for parent, key, pptr in infos:
        info = c.obj(parent, key, pptr)
        if info is not None:
            c.ref(info, "index", f"{pptr}.{key}", "textures", required=True)
            c.integer(info, "texCoord", f"{pptr}.{key}")
            c.number(info, "scale", f"{pptr}.{key}")
            c.number(info, "strength", f"{pptr}.{key}")
    # texture infos inside material extensions (clearcoatTexture, sheenColorTexture, ...)
    stack = [(f"{ptr}.extensions", c.obj(mat, "extensions", ptr) or {})]
    while stack:  # each step takes one object off; the JSON's depth is bounded
        eptr, obj = stack.pop()
        for key, value in obj.items():
            if isinstance(value, dict):
                if key.endswith("Texture"):
                    c.ref(value, "index", f"{eptr}.{key}", "textures", required=True)
                    c.integer(value, "texCoord", f"{eptr}.{key}")
                stack.append((f"{eptr}.{key}", value))
    c.numbers(mat, "emissiveFactor", ptr, 3)
    c.string(mat, "alphaMode", ptr, choices=("OPAQUE", "MASK", "BLEND"))
    c.number(mat, "alphaCutoff", ptr)
    c.boolean(mat, "doubleSided", ptr)

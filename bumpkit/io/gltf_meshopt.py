"""Decoding ``EXT_meshopt_compression`` (and ``KHR_meshopt_compression``) buffer views on read.

A compressed view (extension README, "bufferView properties") names the buffer holding its
compressed bytes (``buffer``, ``byteOffset``, ``byteLength``) and how they decode: ``count``
elements of ``byteStride`` bytes in ``mode`` ATTRIBUTES (stride a multiple of 4, at most 256),
TRIANGLES (count a multiple of 3) or INDICES (stride 2 or 4), with an optional ``filter`` on
ATTRIBUTES. The decoded bytes are the view's own ``byteLength`` at its ``byteOffset`` in its
buffer, which may be a ``fallback`` buffer with no data of its own.

Every field is checked before it is used (the decoded size against the view's byteLength, the
compressed range against the bytes read), and a stream the decoder rejects is an InputError:
hostile input gets one line, never a crash. After decoding, the views and buffers are plain glTF
(the extension removed), so writing the document back writes uncompressed data.
"""

from __future__ import annotations

from ..errors import InputError
from .uris import MAX_RESOURCE_BYTES

NAMES = ("EXT_meshopt_compression", "KHR_meshopt_compression")
_MODES = ("ATTRIBUTES", "TRIANGLES", "INDICES")
_FILTERS = ("NONE", "OCTAHEDRAL", "QUATERNION", "EXPONENTIAL", "COLOR")


def _extension(obj):
    exts = obj.extensions if obj is not None and isinstance(obj.extensions, dict) else {}
    for name in NAMES:
        if name in exts:
            return name, exts[name]
    return None, None


def is_fallback_buffer(buf) -> bool:
    """A buffer the extension marks ``fallback``: its bytes may be absent (the views decode into it)."""
    _, ext = _extension(buf)
    return isinstance(ext, dict) and ext.get("fallback") is True


def _int(ext: dict, key: str, where: str, lo: int, hi: int, default=None) -> int:
    value = ext.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise InputError(f"{where}.{key} must be an integer in [{lo}, {hi}] (got {str(value)[:40]})")
    return value


def decode_views(doc, buffers: list, path: str) -> list:
    """``buffers`` with every compressed view decoded into place; the document made plain.

    ``buffers`` holds the bytes read for each buffer (``None`` for a data-less fallback buffer).
    """
    import meshopt

    views = [(i, v) for i, v in enumerate(doc.bufferViews or []) if _extension(v)[0] is not None]
    out = [None if b is None else b for b in buffers]
    fallback_total = sum(doc.buffers[i].byteLength for i, b in enumerate(buffers) if b is None)
    if fallback_total > MAX_RESOURCE_BYTES:
        raise InputError(f"{path}: meshopt fallback buffers declare {fallback_total} bytes, over the "
                         f"{MAX_RESOURCE_BYTES >> 20} MiB limit")
    decoded = []
    for i, view in views:
        name, ext = _extension(view)
        where = f"{path}: bufferViews[{i}].extensions.{name}"
        if not isinstance(ext, dict):
            raise InputError(f"{where} must be an object")
        b = _int(ext, "buffer", where, 0, len(buffers) - 1)
        if buffers[b] is None:
            raise InputError(f"{where}.buffer {b} is a fallback buffer with no data to decode")
        offset = _int(ext, "byteOffset", where, 0, len(buffers[b]), default=0)
        length = _int(ext, "byteLength", where, 1, len(buffers[b]) - offset)
        stride = _int(ext, "byteStride", where, 1, 256)
        count = _int(ext, "count", where, 1, MAX_RESOURCE_BYTES)
        mode, filt = ext.get("mode"), ext.get("filter", "NONE")
        if mode not in _MODES:
            raise InputError(f"{where}.mode {str(mode)[:40]!r}: must be one of {', '.join(_MODES)}")
        if filt not in _FILTERS or (filt != "NONE" and mode != "ATTRIBUTES"):
            raise InputError(f"{where}.filter {str(filt)[:40]!r}: not a filter of mode {mode}")
        if mode == "ATTRIBUTES" and stride % 4:
            raise InputError(f"{where}.byteStride {stride}: ATTRIBUTES need a multiple of 4")
        if mode != "ATTRIBUTES" and stride not in (2, 4):
            raise InputError(f"{where}.byteStride {stride}: {mode} need 2 or 4")
        if mode == "TRIANGLES" and count % 3:
            raise InputError(f"{where}.count {count}: TRIANGLES need a multiple of 3")
        if count * stride != view.byteLength:
            raise InputError(f"{where}: count {count} x byteStride {stride} = {count * stride} bytes, but the "
                             f"view is {view.byteLength} bytes long")
        data = memoryview(buffers[b])[offset:offset + length]
        try:
            rows = meshopt.decode_gltf_buffer(data, count, stride, mode, None if filt == "NONE" else filt)
        except (ValueError, RuntimeError) as exc:
            raise InputError(f"{where}: corrupt meshopt stream ({exc})") from None
        decoded.append((view, rows.tobytes()))
    for i, buf in enumerate(doc.buffers or []):
        if out[i] is None:
            out[i] = bytearray(buf.byteLength)
    for view, data in decoded:  # every stream decoded from the bytes as read, then placed
        target = out[view.buffer]
        if not isinstance(target, bytearray):
            target = out[view.buffer] = bytearray(target)
        start = view.byteOffset or 0
        target[start:start + len(data)] = data
        view.extensions = {k: v for k, v in view.extensions.items() if k not in NAMES} or None
    for buf in doc.buffers or []:
        if buf.extensions:
            buf.extensions = {k: v for k, v in buf.extensions.items() if k not in NAMES} or None
    doc.extensionsUsed = [e for e in doc.extensionsUsed or [] if e not in NAMES] or None
    doc.extensionsRequired = [e for e in doc.extensionsRequired or [] if e not in NAMES] or None
    return [bytes(b) for b in out]

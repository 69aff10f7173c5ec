"""The options a normal map was made with, stored in the image file itself.

``bumpkit normals`` records its options (kernel, height range, texel or texture size,
strength, convention, edge, channel, invert, blur, the texture's size) so that
``bumpkit verify`` knows the strength the map stands for without being told:

- PNG: a ``tEXt`` chunk with keyword :data:`KEY` holding JSON (PNG 1.2, 4.2.3.1:
  Latin-1 keyword, 1-79 bytes; the JSON is ASCII), placed right after IHDR;
- EXR: a string header attribute named :data:`KEY`;
- glTF: ``bumpkit tangents --normal-map`` copies the record into the normal texture's
  ``extras`` under :data:`KEY` (and the embedded PNG keeps its chunk).

Readers look at the chunks before the first IDAT only, with every length bounded by
the file's size, and ignore chunks they do not know.
"""

from __future__ import annotations

import json
import math
import struct
import zlib

from ..errors import InputError

KEY = "bumpkit:normals"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: the record's fields and their types; unknown fields are dropped on read
FIELDS = {"kernel": str, "height_range": float, "texel_size": float, "texture_size": float,
          "strength": float, "convention": str, "edge": str, "channel": str, "invert": bool,
          "blur": float, "prefilter": str, "alpha": str, "width": int, "height": int, "version": int}
#: a text chunk larger than this is not a record of ours
MAX_TEXT = 1 << 16


def encode_record(options: dict) -> str:
    """The JSON text stored for ``options`` (fields of :data:`FIELDS`; None values dropped)."""
    clean = {k: v for k, v in options.items() if k in FIELDS and v is not None}
    clean.setdefault("version", 1)
    return json.dumps(clean, sort_keys=True, separators=(",", ":"))


def decode_record(text: str, where: str = "normal map") -> dict:
    """The options stored by :func:`encode_record`, checked; InputError on a corrupt record."""
    try:
        raw = json.loads(text)
    except (ValueError, RecursionError):  # RecursionError: nesting deeper than json can parse
        raise InputError(f"{where}: corrupt {KEY} metadata (not JSON)") from None
    if not isinstance(raw, dict):
        raise InputError(f"{where}: corrupt {KEY} metadata (not an object)")
    out = {}
    for name, kind in FIELDS.items():
        if name not in raw or raw[name] is None:
            continue
        value = raw[name]
        ok = isinstance(value, kind) or (kind is float and isinstance(value, int) and not isinstance(value, bool))
        if kind is int and isinstance(value, bool):
            ok = False
        if not ok or (kind is float and not math.isfinite(value)):
            raise InputError(f"{where}: {KEY} metadata field {name!r} is not a valid {kind.__name__}")
        out[name] = kind(value)
    return out


def slope_per_texel(record: dict) -> float | None:
    """Slope per unit of [0, 1] height per texel the map was made with
    (strength x height_range / texel size), or None when the record cannot say."""
    try:
        height_range = record.get("height_range", 1.0)
        strength = record.get("strength", 1.0)
        if record.get("texel_size") is not None:
            texel = record["texel_size"]
        elif record.get("texture_size") is not None and record.get("width"):
            texel = record["texture_size"] / record["width"]
        else:
            texel = 1.0
        k = float(strength) * float(height_range) / float(texel)
    except (TypeError, ZeroDivisionError):
        return None
    return k if math.isfinite(k) and k != 0 else None


def _chunk(kind: bytes, payload: bytes) -> bytes:
    return struct.pack(">I", len(payload)) + kind + payload + struct.pack(">I", zlib.crc32(kind + payload))


def text_chunk(keyword: str, text: str) -> bytes:
    """A complete PNG ``tEXt`` chunk (length, type, data, CRC)."""
    return _chunk(b"tEXt", keyword.encode("latin-1") + b"\0" + text.encode("latin-1"))


def png_with_text(data: bytes, texts: dict[str, str]) -> bytes:
    """``data`` (a PNG) with a tEXt chunk per item inserted right after IHDR."""
    if not data.startswith(PNG_SIGNATURE) or data[12:16] != b"IHDR":
        raise ValueError("png_with_text: not a PNG starting with IHDR")
    end = 8 + 12 + struct.unpack(">I", data[8:12])[0]
    return data[:end] + b"".join(text_chunk(k, v) for k, v in texts.items()) + data[end:]


def png_texts(data: bytes) -> dict[str, str]:
    """The tEXt and (uncompressed) iTXt entries of a PNG's header chunks (before IDAT)."""
    out: dict[str, str] = {}
    if not data.startswith(PNG_SIGNATURE):
        return out
    i = 8
    while i + 8 <= len(data):  # each step moves past one whole chunk, or stops
        length = struct.unpack(">I", data[i:i + 4])[0]
        kind = data[i + 4:i + 8]
        if kind in (b"IDAT", b"IEND") or i + 12 + length > len(data):
            break
        if kind in (b"tEXt", b"iTXt") and length <= MAX_TEXT:
            payload = data[i + 8:i + 8 + length]
            key, _, rest = payload.partition(b"\0")
            if kind == b"tEXt":
                out[key.decode("latin-1")] = rest.decode("latin-1")
            elif rest[:1] == b"\0":  # iTXt, compression flag 0: method, language, keyword, text
                parts = rest[2:].split(b"\0", 2)
                if len(parts) == 3:
                    out[key.decode("latin-1")] = parts[2].decode("utf-8", "replace")
        i += 12 + length
    return out


def record_from_png(data: bytes, where: str = "normal map") -> dict | None:
    """The normals record of PNG bytes, or None when it has none."""
    text = png_texts(data).get(KEY)
    return None if text is None else decode_record(text, where)

"""The options a normal map was made with, stored in the image file itself.

``bumpkit normals`` records its options (kernel, height range, texel or texture size,
strength, convention, edge, channel, invert, blur, the texture's size) so that
``bumpkit verify`` knows the strength the map stands for without being told:

- PNG: a ``tEXt`` chunk with keyword :data:`KEY` holding JSON (PNG 1.2, 4.2.3.1:
  Latin-1 keyword, 1-79 bytes; the JSON is ASCII), placed right after IHDR;
- EXR: a string header attribute named :data:`KEY`;
- glTF: ``bumpkit tangents --normal-map`` copies the record into the normal texture's
  ``extras`` under :data:`KEY` (and the embedded PNG keeps its chunk).

The record's fields and the range each must be in are defined once, with the options,
in :mod:`bumpkit.maps.normalmap_options` (:data:`~bumpkit.maps.normalmap_options.RECORD_FIELDS`);
this module stores and finds the JSON. Readers look at the chunks before the first IDAT
only, with every length bounded by the file's size, and ignore chunks they do not know.
"""

from __future__ import annotations

import json
import struct
import warnings
import zlib

from ..errors import InputError
from .jsontext import json_text
from ..maps.normalmap_options import check_record

KEY = "bumpkit:normals"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: a text chunk larger than this is not a record of ours
MAX_TEXT = 1 << 16


def encode_record(record: dict) -> str:
    """The JSON text stored for a record
    (:meth:`bumpkit.maps.normalmap_options.NormalMapOptions.to_record`), checked as it will
    be read (:func:`~bumpkit.maps.normalmap_options.check_record`: InputError if it would not be)."""
    clean = check_record(record, "normal map record to write")
    clean.setdefault("version", 1)
    return json_text(clean, where="normal map record", sort_keys=True, separators=(",", ":"))


def record_metadata(record: dict) -> dict[str, str]:
    """``{KEY: JSON}``: the ``metadata=`` of :func:`bumpkit.io.images.write_image` (PNG tEXt
    chunk, EXR header attribute), or the ``texts`` of :func:`png_with_text` for PNG bytes,
    that attaches ``record`` to a normal map. A record holds the fields its maker knows:
    ``bumpkit normals`` writes :meth:`NormalMapOptions.to_record
    <bumpkit.maps.normalmap_options.NormalMapOptions.to_record>`; a map not made from a
    height (a bake) may write only ``{"convention": ..., "width": W, "height": H}``."""
    return {KEY: encode_record(record)}


def decode_record(text: str, where: str = "normal map") -> dict:
    """The record stored by :func:`encode_record`, every field range-checked; InputError on a corrupt one."""
    try:
        raw = json.loads(text)
    except (ValueError, RecursionError):  # RecursionError: nesting deeper than json can parse
        raise InputError(f"{where}: corrupt {KEY} record (not JSON)") from None
    return check_record(raw, where)


def read_record(value, where: str = "normal map") -> dict | None:
    """A stored record, checked, or None: ``value`` is its JSON text, the object itself (a
    glTF texture's ``extras[KEY]``), or None (no record).

    A corrupt record is one warning (its first bad field) and is ignored: the map is still
    usable, only what it was made with is unknown.
    """
    if value is None:
        return None
    try:
        return decode_record(value, where) if isinstance(value, str) else check_record(value, where)
    except InputError as exc:
        warnings.warn(f"{exc}; ignored", stacklevel=2)
        return None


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


#: the PNG text chunks (PNG 1.2, 4.2.3): ancillary, and zTXt/iTXt hold deflate streams that
#: libpng would inflate whole (200 zTXt chunks in a 1.5 MB file: 1.59 GB and 13 s)
TEXT_CHUNKS = (b"tEXt", b"zTXt", b"iTXt")


def png_without_texts(data: bytes) -> bytes:
    """``data`` (a PNG) without its text chunks, for the decoder: bumpkit reads the one record
    it needs itself (:func:`png_texts`: stored, never inflated, at most :data:`MAX_TEXT`
    bytes), so libpng never inflates the others. ``data`` itself when it has none; a chunk
    whose length runs past the file ends the walk (the decoder reports the damage)."""
    if not data.startswith(PNG_SIGNATURE):
        return data
    keep, start, i, n = [], 0, 8, len(data)
    while i + 12 <= n:  # each step moves past one whole chunk, or stops
        length = struct.unpack(">I", data[i:i + 4])[0]
        kind = data[i + 4:i + 8]
        end = i + 12 + length
        if end > n:
            break
        if kind in TEXT_CHUNKS:
            keep.append(data[start:i])
            start = end
        i = end
        if kind == b"IEND":
            break
    if not keep:
        return data
    keep.append(data[start:])
    return b"".join(keep)


def record_from_png(data: bytes, where: str = "normal map") -> dict | None:
    """The normals record of PNG bytes, or None when it has none (or a corrupt one: :func:`read_record`)."""
    return read_record(png_texts(data).get(KEY), where)

"""JSON as bumpkit writes it: valid JSON only (no NaN, no Infinity), wherever it is written.

Python's ``json`` writes ``NaN`` and ``Infinity`` by default, which no JSON reader accepts.
Every JSON bumpkit writes goes through :func:`json_bytes` or :func:`json_text`
(``allow_nan=False``; a test walks the package for other ``json.dump`` calls): a report, where a
statistic can legitimately have no value, has its non-finite numbers written as ``null``
(``nulls=True``); anywhere else a non-finite number is refused with an :class:`InputError`
naming where it is.
"""

from __future__ import annotations

import json
import math

from ..errors import InputError


def json_safe(value):
    """``value`` with every non-finite float (an undefined statistic) replaced by None,
    so that the JSON written is valid: JSON has no NaN or Infinity."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def _first_non_finite(value, path: str = ""):
    if isinstance(value, float) and not math.isfinite(value):
        return path or "value", value
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, (list, tuple)) else ()
    for k, v in items:
        found = _first_non_finite(v, f"{path}.{k}" if isinstance(k, str) else f"{path}[{k}]")
        if found:
            return found
    return None


def json_text(data, *, where: str, nulls: bool = False, **kwargs) -> str:
    """``json.dumps(data, allow_nan=False, **kwargs)``; with ``nulls`` non-finite numbers become
    null, else one is an InputError (``WHERE: KEY is VALUE; JSON has no NaN or Infinity``)."""
    if nulls:
        data = json_safe(data)
    try:
        return json.dumps(data, allow_nan=False, **kwargs)
    except ValueError:
        found = _first_non_finite(data)
        if found is None:
            raise
        key, value = found
        raise InputError(f"{where}: {key.lstrip('.')} is {value}; JSON has no NaN or Infinity, "
                         "so it is not written") from None


def json_bytes(data, *, where: str, nulls: bool = False, indent: int | None = 2) -> bytes:
    """A JSON file's bytes: :func:`json_text` with ``indent`` and a final newline, UTF-8."""
    return (json_text(data, where=where, nulls=nulls, indent=indent) + "\n").encode()

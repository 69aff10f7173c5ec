"""glTF's packed occlusion-roughness-metallic texture: packing three gray maps, and splitting one.

glTF 2.0 reads occlusion from the R channel of ``occlusionTexture`` and roughness from G,
metallic from B of ``metallicRoughnessTexture`` (spec 3.9.2 and 3.9.3); one ORM image serves
both. A channel without a map is filled with a constant (its factor: glTF's defaults are
occlusion 1, roughness 1, metallic 1, which the material's factors then scale).

Arrays in [0, 1] float, ``(H, W)`` each; the packed image is ``(H, W, 3)``.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError

ORM_CHANNELS = ("occlusion", "roughness", "metallic")
#: fill value of a missing channel
DEFAULT_FILL = {"occlusion": 1.0, "roughness": 1.0, "metallic": 1.0}


def pack_orm(occlusion=None, roughness=None, metallic=None, *,
             fill: dict | None = None) -> tuple[np.ndarray, list[str]]:
    """``(H, W, 3)`` float32 ORM image and the names of the channels that were filled.

    Each given map is ``(H, W)`` in [0, 1]; all must have the same size; at least one is
    needed. Missing ones take ``fill[name]`` (default :data:`DEFAULT_FILL`).
    """
    fill = {**DEFAULT_FILL, **(fill or {})}
    maps = dict(zip(ORM_CHANNELS, (occlusion, roughness, metallic)))
    given = {k: np.asarray(v, np.float32) for k, v in maps.items() if v is not None}
    if not given:
        raise InputError("pack_orm: give at least one of occlusion, roughness, metallic")
    shapes = {k: v.shape for k, v in given.items()}
    for k, s in shapes.items():
        if len(s) != 2:
            raise InputError(f"{k} map of shape {s}: expected one channel (H, W)")
    if len(set(shapes.values())) > 1:
        raise InputError("ORM maps differ in size: " + ", ".join(f"{k} {s[1]}x{s[0]}" for k, s in shapes.items()))
    shape = next(iter(shapes.values()))
    filled = []
    out = np.empty(shape + (3,), np.float32)
    for i, k in enumerate(ORM_CHANNELS):
        if k in given:
            out[..., i] = given[k]
        else:
            f = float(fill[k])
            if not 0 <= f <= 1:
                raise InputError(f"{k} fill={f}: must be in [0, 1]")
            out[..., i] = f
            filled.append(k)
    return out, filled


def split_orm(image) -> dict[str, np.ndarray]:
    """The three channels of an ORM image ``(H, W, 3|4)`` by name (views, the stored dtype)."""
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] < 3:
        channels = 1 if img.ndim == 2 else img.shape[2]
        raise InputError(f"ORM image with {channels} channel(s): expected 3 (R occlusion, G roughness, B metallic)")
    return {k: img[..., i] for i, k in enumerate(ORM_CHANNELS)}

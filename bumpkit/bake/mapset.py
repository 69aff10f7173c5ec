"""The bake's map set beyond normals, height and AO: which maps read HIGH's vertices at the hit,
how many channels each has, what an unbaked texel holds, and the ID map's parts and colours.

The per-hit work is in the C kernel (``bumpkit/csrc/bake.c``: interpolated attributes,
thickness and bent-normal rays); the maps' definitions are in the README (bake section).
"""

from __future__ import annotations

import numpy as np

from ..mesh.curvature import vertex_mean_curvature

from ..errors import InputError
from ..mesh.model import Primitive
from ..mesh.scene import SceneArrays
from .groups import placement_names

#: maps read from HIGH's vertices at the hit (interpolated attributes), in their channel order
ATTRIBUTE_MAPS = ("position", "curvature", "id", "vertex-color")
#: maps of three channels (the rest have one)
VECTOR_MAPS = ("normal", "object-normal", "position", "bent-normal", "id", "vertex-color", "base-color")
#: the value of every map where nothing was baked (before padding fills it)
BACKGROUNDS = {"normal": [0.0, 0.0, 1.0], "object-normal": [0.0, 0.0, 1.0], "height": [0.0], "ao": [1.0],
               "curvature": [0.5], "thickness": [0.0], "position": [0.0, 0.0, 0.0], "bent-normal": [0.0, 0.0, 1.0],
               "id": [0.0, 0.0, 0.0], "vertex-color": [0.0, 0.0, 0.0], "base-color": [0.0, 0.0, 0.0]}
#: default curvature scale: this share of HIGH's bounding-box diagonal
CURVATURE_DIAGONAL_SHARE = 0.01
#: the golden-ratio hue step of the ID map's colours
ID_HUE_STEP = 0.6180339887498949


def id_parts(high, high_prims: list[Primitive], scene: SceneArrays) -> tuple[np.ndarray, list[str]]:
    """The ID map's part of every HIGH placement: its material where HIGH's primitives have more
    than one, else the placement itself. Returns ((placements,) int64 part index, part names)."""
    materials = [high_prims[p.primitive].material for p in scene.placements]
    keys = [m if isinstance(m, (int, np.integer)) or m is None else (getattr(m, "name", "") or id(m))
            for m in materials]
    names = placement_names(high)
    if len(set(keys)) > 1:
        order = list(dict.fromkeys(keys))
        return (np.array([order.index(k) for k in keys], np.int64),
                [f"material {k}" if not isinstance(k, str) else k for k in order])
    return np.arange(len(scene.placements), dtype=np.int64), [n or f"part {i}" for i, n in enumerate(names)]


def id_colours(k: int) -> np.ndarray:
    """(k, 3) float32: the ID map's colour of part i, HSV(frac(i ID_HUE_STEP), 0.65, 0.95) as RGB
    (stored as is, not colour-managed)."""
    import colorsys

    return np.array([colorsys.hsv_to_rgb((i * ID_HUE_STEP) % 1.0, 0.65, 0.95) for i in range(k)],
                    np.float32).reshape(-1, 3)


def high_attributes(layout: list, placed: SceneArrays, label: str, parts) -> np.ndarray | None:
    """(nh, k) float32 HIGH vertex attributes of the maps read at the hit, in channel order, or None."""
    columns = []
    for name in (m for m in ATTRIBUTE_MAPS if m in layout):
        if name == "position":
            columns.append(placed.positions)
        elif name == "curvature":
            columns.append(vertex_mean_curvature(placed.positions, placed.triangles, placed.normals)[:, None])
        elif name == "id":
            per_vertex = np.repeat(parts, np.diff(placed.vertex_offsets))
            columns.append(id_colours(int(parts.max()) + 1)[per_vertex])
        else:
            if placed.colors is None:
                raise InputError(f"{label}: has no vertex colours (COLOR_0) to transfer (vertex-color map)")
            columns.append(placed.colors[:, :3])
    if not columns:
        return None
    return np.ascontiguousarray(np.concatenate(columns, axis=1), np.float32)

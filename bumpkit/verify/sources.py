"""What verify compares: which normal map, the strength it stands for, and the height.

A tangent-space normal map holds slopes per texel: made with slope factor
``k = strength x height_range / texel_size`` (height in [0, 1] units per texel, see
:func:`bumpkit.maps.normalmap.slope_scale`), it stands for a relief that tilts a
normal by ``atan(k x dh/dtexel)``. On a mesh whose UVs put ``t`` texels of the map in a
world unit, the displacement of height 1.0 that tilts the same is ``k / t``. So the
reference's scale follows from ``k`` and the mesh, and ``k`` comes from, in order:

1. the caller (the same options ``bumpkit normals`` takes);
2. the record ``bumpkit normals`` stored in the map (:mod:`bumpkit.io.mapmeta`; in a
   GLB, the normal texture's extras or the embedded PNG);
3. a least-squares fit of the map's x slopes (red channel, the same in both green
   conventions, so a wrong convention still fails) to the height's x gradient, said
   in the report as such.

With no height at all, the normal map is integrated (:func:`normal_to_height`, periodic
least squares: the map's mean slope, which no tileable height can hold, is removed and
reported); then verify checks the tangent frames and the green convention against the
relief the map itself describes, not whether that relief is the intended one.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..io.images import read_image, read_normal_map  # noqa: F401  (verify's callers import it from here)
from ..io.mapmeta import KEY, read_record, record_from_png
from ..maps.integrate import normal_slopes, normal_to_height
from ..maps.normalmap import DEFAULT_EDGE, smooth_height, unit_height
from ..render.gltfmaterial import texture_bytes

#: options with the names and meaning of ``bumpkit normals``'


def mesh_normal_texture(mesh_file) -> dict | None:
    """The normal texture of the first glTF material that has one, or None.

    Returns a dict: ``image`` (decoded array), ``record`` (options or None), ``tex_coord``
    (0 or 1), ``label`` (for messages).
    """
    doc = getattr(mesh_file, "document", None)
    if doc is None:
        return None
    import imagecodecs

    for prim in mesh_file.primitives:
        m = prim.material
        if not isinstance(m, int) or not 0 <= m < len(doc.materials or []):
            continue
        info = doc.materials[m].normalTexture
        if info is None or info.index is None:
            continue
        where = f"{mesh_file.path} material {m} normal texture"
        data, texture = texture_bytes(mesh_file, info.index, where)
        extras = texture.extras if isinstance(texture.extras, dict) else {}
        record = read_record(extras.get(KEY), where) if KEY in extras else record_from_png(data, where)
        try:
            image = np.asarray(imagecodecs.imread(data))
        except Exception as exc:  # corrupt embedded image
            raise InputError(f"{where}: cannot decode ({type(exc).__name__}: {exc})") from None
        return {"image": image, "record": record, "tex_coord": int(info.texCoord or 0), "label": where,
                "scale": float(info.scale if info.scale is not None else 1.0)}
    return None


def record_height(image: np.ndarray, record: dict | None) -> np.ndarray:
    """(H, W) float32 height in [0, 1] from a height image, as ``bumpkit normals`` read it
    (its channel, invert and blur from ``record``)."""
    record = record or {}
    h = smooth_height(unit_height(image, channel=record.get("channel")), float(record.get("blur") or 0.0),
                      record.get("edge", DEFAULT_EDGE))
    return 1.0 - h if record.get("invert") else h


def unit_normals(normal_map: np.ndarray) -> np.ndarray:
    """Encoded map (8/16-bit, or float encoded (n + 1) / 2, or float raw vectors) ->
    what :func:`normal_slopes` reads (integers stay encoded, floats become vectors)."""
    a = np.asarray(normal_map)[..., :3]
    if a.dtype.kind == "f" and float(a.min()) >= -1e-3:
        return a.astype(np.float32) * 2.0 - 1.0
    return a


def fit_slope(normal_map: np.ndarray, height01: np.ndarray) -> float | None:
    """k that best maps the height's x gradient (central, wrap) onto the map's x slopes,
    or None when the shapes differ or the height is flat."""
    if normal_map.shape[:2] != height01.shape:
        return None
    sx, _ = normal_slopes(unit_normals(normal_map), convention="opengl")
    h = height01.astype(np.float64)
    gx = (np.roll(h, -1, 1) - np.roll(h, 1, 1)) * 0.5
    den = float((gx * gx).sum())
    if not den > 0:
        return None
    k = float((np.asarray(sx, np.float64) * gx).sum() / den)
    return k if np.isfinite(k) and k > 0 else None


def integrated_height(normal_map: np.ndarray, convention: str) -> tuple[np.ndarray, float, float]:
    """(height in [0, 1] (H, W) float32, k, mean slope in degrees) integrated from a normal map.

    The FFT integration is periodic: the map's mean slope is not representable and is
    dropped (its size is returned so the report can say it).
    """
    normal_map = unit_normals(normal_map)
    sx, sy = normal_slopes(normal_map, convention=convention)
    mean_slope = float(np.degrees(np.arctan(np.hypot(float(np.mean(sx)), float(np.mean(sy))))))
    h = normal_to_height(normal_map, convention=convention, method="fft", kernel="central")
    lo, hi = float(h.min()), float(h.max())
    if not hi > lo:
        raise InputError("the normal map is flat: there is no relief to verify")
    return ((h - lo) / (hi - lo)).astype(np.float32), hi - lo, mean_slope


def displacement_scale(k: float, texels_per_unit: float, height_shape, map_shape) -> float:
    """World displacement of height 1.0 that a map of slope factor ``k`` stands for.

    ``texels_per_unit`` counts texels of the *height* image; the map's texels are
    ``map width / height width`` times as many per unit.
    """
    per_map_texel = float(texels_per_unit) * float(map_shape[1]) / float(height_shape[1])
    return float(k) / per_map_texel

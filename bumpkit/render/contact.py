"""The verification contact sheet: per view, the bump render, the displacement render,
both normal buffers and the error heatmap; then the maps themselves.

Heatmap: angle 0 .. 2 x threshold through the thermal ramp of :mod:`bumpkit.maps.colour`
(black -> blue -> ... -> white); pixels left out by the fairness masks are dark gray,
the background black.
"""

from __future__ import annotations

import numpy as np
from ..io.images import write_image
from ..maps.colour import heat_ramp

TILE = 256
LABEL_H = 14


def _to_rgb8(image: np.ndarray) -> np.ndarray:
    a = np.asarray(image)
    if a.dtype != np.uint8:
        a = np.round(np.clip(a, 0.0, 1.0) * 255).astype(np.uint8)
    if a.ndim == 2:
        a = np.repeat(a[:, :, None], 3, axis=2)
    if a.shape[2] == 4:  # over black
        rgb = a[..., :3].astype(np.float32) * (a[..., 3:4] / 255.0)
        a = np.round(rgb).astype(np.uint8)
    return a[..., :3]


def _tile(image: np.ndarray, label: str):
    from PIL import Image, ImageDraw

    im = Image.fromarray(_to_rgb8(image))
    im.thumbnail((TILE, TILE), Image.Resampling.BILINEAR)
    canvas = Image.new("RGB", (TILE, TILE + LABEL_H), (24, 24, 24))
    canvas.paste(im, ((TILE - im.width) // 2, LABEL_H + (TILE - im.height) // 2))
    ImageDraw.Draw(canvas).text((3, 1), label, fill=(230, 230, 230))
    return canvas


def normals_to_rgb(normals: np.ndarray, covered: np.ndarray) -> np.ndarray:
    rgb = np.clip(normals * 0.5 + 0.5, 0.0, 1.0)
    return np.where(covered[..., None], rgb, 0.0)


def error_heatmap(angles: np.ndarray, mask: np.ndarray, covered: np.ndarray, threshold: float) -> np.ndarray:

    rgb = heat_ramp(angles / (2.0 * threshold))
    rgb = np.where(mask[..., None], rgb, np.where(covered[..., None], 0.25, 0.0))
    return rgb.astype(np.float32)


def contact_sheet(result) -> np.ndarray:
    """(H, W, 3) uint8 sheet for a :class:`bumpkit.verify.height_check.VerifyResult` kept with images."""
    from PIL import Image

    rows = []
    for view in result.views:
        im = view.images
        if "angle_map" not in im:
            continue
        tiles = []
        if "bump_lit" in im:
            tiles.append(_tile(im["bump_lit"], f"{view.name}: normal map + tangents"))
        if "disp_lit" in im:
            tiles.append(_tile(im["disp_lit"], "displaced geometry"))
        tiles.append(_tile(normals_to_rgb(im["bump"], im["covered"]), "bump normals (world)"))
        tiles.append(_tile(normals_to_rgb(im["disp"], im["covered"]), "reference normals"))
        tiles.append(_tile(error_heatmap(im["angle_map"], im["mask"], im["covered"], result.threshold),
                           f"error 0-{2 * result.threshold:g} deg: mean {view.mean:.2f} p95 {view.p95:.2f}"))
        rows.append(tiles)
    maps = result.maps
    map_tiles = []
    if "height" in maps:
        h = np.asarray(maps["height"], np.float32)
        span = float(h.max() - h.min()) or 1.0
        map_tiles.append(_tile((h - h.min()) / span, "height map"))
    if "normal_map" in maps:
        n = np.asarray(maps["normal_map"])
        map_tiles.append(_tile(n if n.dtype == np.uint8 else n.astype(np.float32)
                               if n.dtype.kind == "f" else (n / 65535.0).astype(np.float32), "normal map"))
    if map_tiles:
        rows.append(map_tiles)
    width = max(len(r) for r in rows) * TILE
    sheet = Image.new("RGB", (width, len(rows) * (TILE + LABEL_H)), (0, 0, 0))
    for j, row in enumerate(rows):
        for i, tile in enumerate(row):
            sheet.paste(tile, (i * TILE, j * (TILE + LABEL_H)))
    return np.asarray(sheet)


def write_contact_sheet(path, result, *, force: bool = False, inputs=()):

    return write_image(path, contact_sheet(result), force=force, inputs=inputs)

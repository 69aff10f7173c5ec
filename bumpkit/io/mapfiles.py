"""The texture-space toolkit (:mod:`bumpkit.maps`) at the file level: read, check the image's kind,
compute, write.

One function per ``bumpkit maps`` command. Each checks every output before the work (an
existing one is refused without ``force``, an input is never overwritten), reads its
inputs with :func:`bumpkit.io.images.read_image` (NaN/Inf in float images are refused
there), refuses an image of the wrong kind (:mod:`bumpkit.maps.image_kinds`), calls the
array functions of :mod:`bumpkit.maps`, and writes each output atomically. Each returns
``(written paths, summary dict)``; the summary holds the figures a caller prints.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from ..conventions import DEFAULT_CONVENTION
from ..errors import InputError, OutputError
from .images import quantise, read_image, read_normal_map, unit_samples, write_image
from .outputs import check_output
from ..maps import channels, curvature, detail_blend, height_ao, normal_utils, tileable
from ..maps.image_kinds import (
    check_gray,
    check_height_map,
    check_normal_map,
    looks_like_normal_map,
)
from ..maps.integrability import detect_convention
from ..maps.integrate import normal_to_height
from ..maps.normalmap import (
    DEFAULT_EDGE,
    DEFAULT_KERNEL,
    NormalMapOptions,
    decode_normals,
    encode_normals,
    height_from_image,
)

#: maps ``make_maps_files`` makes, and the file stem suffix of each
MAKEABLE = ("curvature", "cavity", "edge", "ao")
SOURCES = ("auto", "height", "normal")
DEFAULT_BITS = 8


def suffix_for(bits: int) -> str:
    return ".exr" if bits == 32 else ".png"


@dataclasses.dataclass(frozen=True)
class MapsOptions:
    """Options of :func:`make_maps_files`, the one definition of their defaults (the CLI reads them).

    Physical units: ``height_range``/``strength`` apply to a height-map input only (a normal
    map already holds its slopes); ``texel_size``/``texture_size`` to both, defaulting to the
    normal map's ``bumpkit:normals`` record, else 1. ``convention`` defaults to the record's,
    else OpenGL. ``curvature_range`` (1 / world unit) saturates the curvature maps (default:
    the 99th percentile of |H|). AO: ``ao_radius`` in world units, ``ao_directions``.
    """

    make: tuple = ("curvature",)
    source: str = "auto"
    height_range: float | None = None
    strength: float | None = None
    texel_size: float | None = None
    texture_size: float | None = None
    convention: str | None = None
    edge: str = DEFAULT_EDGE
    kernel: str = DEFAULT_KERNEL
    channel: str | None = None
    scales: tuple = curvature.DEFAULT_SCALES
    curvature_range: float | None = None
    ao_radius: float | None = None
    ao_directions: int = height_ao.DEFAULT_DIRECTIONS
    ao_steps: int = height_ao.DEFAULT_STEPS
    bits: int = DEFAULT_BITS


MAPS_DEFAULTS = MapsOptions()


def _check_outputs(paths, force, inputs):
    if len({Path(p).resolve() for p in paths}) != len(paths):
        raise OutputError(f"{paths[0]}: two outputs would have the same name")
    for p in paths:
        check_output(p, force=force, inputs=inputs)


def make_map_paths(src, out_dir, make, bits) -> dict[str, Path]:
    src, out_dir = Path(src), Path(out_dir)
    return {m: out_dir / f"{src.stem}_{m}{suffix_for(bits)}" for m in make}


def make_maps_files(src, out_dir, options: MapsOptions = MAPS_DEFAULTS, *, force: bool = False):
    """Curvature, cavity, edge mask and AO of a height or normal map, written as
    ``OUT_DIR/NAME_MAP.png`` (``.exr`` for 32 bits), each a gray image in [0, 1]."""
    src, out_dir = Path(src), Path(out_dir)
    bad = [m for m in options.make if m not in MAKEABLE]
    if bad or not options.make:
        raise InputError(f"make={options.make!r}: choose from {', '.join(MAKEABLE)}")
    if options.source not in SOURCES:
        raise InputError(f"source={options.source!r}: expected one of {', '.join(SOURCES)}")
    if out_dir.exists() and not out_dir.is_dir():
        raise OutputError(f"{out_dir}: exists and is not a directory")
    paths = make_map_paths(src, out_dir, options.make, options.bits)
    if out_dir.is_dir():
        _check_outputs(list(paths.values()), force, [src])
    image, record = read_normal_map(src)
    record = record or {}
    kind = options.source
    if kind == "auto":
        kind = "normal" if looks_like_normal_map(image) else "height"
    summary = {"source": kind, "seconds": {}}
    texel_size, texture_size = options.texel_size, options.texture_size
    if kind == "normal":
        check_normal_map(image, str(src))
        for name in ("height_range", "strength", "channel"):
            if getattr(options, name) is not None:
                raise InputError(f"{src}: {name} applies to a height map; a normal map holds its slopes already",
                                 option="source", value="height", advice="to read the image as a height map")
        if texel_size is None and texture_size is None:
            texel_size, texture_size = record.get("texel_size"), record.get("texture_size")
        convention = options.convention or record.get("convention", DEFAULT_CONVENTION)
    else:
        check_height_map(image, str(src))
        convention = options.convention or DEFAULT_CONVENTION
    W = image.shape[1]
    nm = NormalMapOptions(kernel=options.kernel, height_range=options.height_range or 1.0, texel_size=texel_size,
                          texture_size=texture_size, strength=options.strength or 1.0, edge=options.edge,
                          convention=convention)
    texel = curvature.texel_size_of(nm, W)
    summary.update(convention=convention, texel_size=texel)
    out = {}
    if {"curvature", "cavity", "edge"} & set(options.make):
        t0 = time.perf_counter()
        if kind == "normal":
            H = curvature.normal_map_curvature(image, texel_size=texel, convention=convention,
                                               edge=options.edge, scales=options.scales)
        else:
            H = curvature.height_curvature(height_from_image(image, channel=options.channel), nm,
                                           scales=options.scales)
        r = curvature.resolve_range(H, options.curvature_range)
        summary["curvature_range"] = r
        makers = {"curvature": curvature.curvature_map, "cavity": curvature.cavity_map, "edge": curvature.edge_mask}
        for m in options.make:
            if m in makers:
                out[m] = makers[m](H, r)
        summary["seconds"]["curvature"] = time.perf_counter() - t0
        del H
    if "ao" in options.make:
        t0 = time.perf_counter()
        if kind == "normal":  # the height the map stands for, in world units (exact for wrap)
            h = normal_to_height(image, convention=convention, kernel=record.get("kernel", options.kernel),
                                 texel_size=texel)
            scale = {"height_range": 1.0, "texel_size": texel}
        else:
            h = height_from_image(image, channel=options.channel)
            scale = {"height_range": nm.height_range, "strength": nm.strength, "texel_size": texel_size,
                         "texture_size": texture_size}
        out["ao"] = height_ao.height_ao(h, radius=options.ao_radius, directions=options.ao_directions,
                                        steps=options.ao_steps, edge=options.edge, **scale)
        summary["seconds"]["ao"] = time.perf_counter() - t0
    out_dir.mkdir(parents=True, exist_ok=True)
    written = {m: write_image(paths[m], quantise(out[m], options.bits), force=force, inputs=[src])
               for m in options.make}
    return written, summary


def _normal_image_out(normals, like: np.ndarray) -> np.ndarray:
    """Unit normals encoded at the bit depth of the image they came from (float -> 32-bit)."""
    bits = {np.dtype(np.uint8): 8, np.dtype(np.uint16): 16}.get(like.dtype, 32)
    return encode_normals(normals, bits)


def blend_files(base, detail, out, *, method=detail_blend.DEFAULT_METHOD,
                detail_strength=detail_blend.DEFAULT_DETAIL_STRENGTH, detail_scale=detail_blend.DEFAULT_DETAIL_SCALE,
                mask=None, convention=DEFAULT_CONVENTION, detail_convention=None, force=False):
    """The base normal map with the detail blended in, written at the base's bit depth."""
    inputs = [base, detail] + ([mask] if mask else [])
    check_output(out, force=force, inputs=inputs)
    b = check_normal_map(read_image(base), str(base))
    d = check_normal_map(read_image(detail), str(detail))
    m = unit_samples(check_gray(read_image(mask), str(mask))) if mask else None
    n = detail_blend.blend_normals(decode_normals(b), decode_normals(d), method=method,
                                   detail_strength=detail_strength, detail_scale=detail_scale, mask=m,
                                   convention=convention, detail_convention=detail_convention)
    return {"output": write_image(out, _normal_image_out(n, b), force=force, inputs=inputs)}, {"method": method}


def tileable_files(src, out, *, mode=tileable.DEFAULT_MODE, band=tileable.DEFAULT_BAND, kind="auto", force=False):
    """``src`` made tileable (``kind``: ``normal`` works on unit vectors, ``image`` per channel;
    ``auto`` reads a normal map as one), at its own bit depth; the summary has the seam energy
    (mean squared wrap-around difference) and the interior's, before and after."""
    check_output(out, force=force, inputs=[src])
    image = read_image(src)
    if kind == "auto":
        kind = "normal" if looks_like_normal_map(image) else "image"
    if kind == "normal":
        check_normal_map(image, str(src))
        u = decode_normals(image)
        result = tileable.make_tileable(u, mode=mode, band=band, normals=True)
        pixels = _normal_image_out(result.astype(np.float32), image)
    elif kind == "image":
        u = unit_samples(image)
        result = tileable.make_tileable(u, mode=mode, band=band)
        bits = {np.dtype(np.uint8): 8, np.dtype(np.uint16): 16}.get(image.dtype, 32)
        pixels = quantise(np.clip(result, 0, 1), bits) if bits != 32 else result.astype(np.float32)
    else:
        raise InputError(f"kind={kind!r}: expected auto, normal or image")
    before, after = tileable.seam_energy(u), tileable.seam_energy(result)
    written = write_image(out, pixels, force=force, inputs=[src])
    return {"output": written}, {"kind": kind, "mode": mode, "seam_before": before[0], "interior_before": before[1],
                                 "seam_after": after[0], "interior_after": after[1]}


def pack_orm_files(out, occlusion=None, roughness=None, metallic=None, *, fill=None, force=False):
    """ORM image (R occlusion, G roughness, B metallic) from up to three gray maps, at the
    deepest input's bit depth (8 or 16; float inputs give 16); ``summary["filled"]`` names
    the channels filled from ``fill`` (their factors)."""
    named = {"occlusion": occlusion, "roughness": roughness, "metallic": metallic}
    inputs = [p for p in named.values() if p]
    check_output(out, force=force, inputs=inputs)
    images = {k: read_image(p) for k, p in named.items() if p}
    grays = {k: check_gray(v, str(named[k])) for k, v in images.items()}
    packed, filled = channels.pack_orm(**{k: unit_samples(v) for k, v in grays.items()}, fill=fill)
    bits = 8 if all(v.dtype == np.uint8 for v in grays.values()) else 16
    return ({"output": write_image(out, quantise(packed, bits), force=force, inputs=inputs)},
            {"filled": filled, "bits": bits})


def split_orm_files(src, out_dir, *, force=False):
    """The three channels of an ORM image as ``NAME_occlusion.png`` etc. in ``out_dir``, as stored."""
    src, out_dir = Path(src), Path(out_dir)
    if not out_dir.is_dir():
        raise OutputError(f"{out_dir}: output directory does not exist")
    image = read_image(src)
    parts = channels.split_orm(image)
    suffix = ".exr" if image.dtype.kind == "f" else ".png"
    paths = {k: out_dir / f"{src.stem}_{k}{suffix}" for k in parts}
    _check_outputs(list(paths.values()), force, [src])
    return {k: write_image(paths[k], np.ascontiguousarray(v), force=force, inputs=[src]) for k, v in parts.items()}, {}


def flip_green_files(src, out, *, force=False):
    """The normal map with green flipped (OpenGL <-> DirectX), same bit depth, exact."""
    check_output(out, force=force, inputs=[src])
    image = check_normal_map(read_image(src), str(src))
    return {"output": write_image(out, normal_utils.flip_green(image), force=force, inputs=[src])}, {}


def renormalize_files(src, out, *, force=False):
    """The normal map renormalised (z >= 0, zero vectors +Z), with the checks' counts in the summary."""
    check_output(out, force=force, inputs=[src])
    image = read_image(src)
    if image.ndim != 3 or image.shape[2] < 3:
        check_normal_map(image, str(src))  # the one-line refusal of a 1-channel image
    n, checks = normal_utils.renormalize(image, checks=True)
    if checks.looks_like_height:
        raise InputError(f"{src}: {checks.summary()}; refusing to renormalise it")
    return {"output": write_image(out, _normal_image_out(n, image), force=force, inputs=[src])}, {"checks": checks}


def resize_files(src, out, size: tuple[int, int], *, edge=DEFAULT_EDGE, force=False):
    """The normal map resampled on its unit vectors to ``size`` = (height, width)."""
    check_output(out, force=force, inputs=[src])
    image = check_normal_map(read_image(src), str(src))
    n = normal_utils.resize_normals(decode_normals(image), size, edge=edge)
    return {"output": write_image(out, _normal_image_out(n, image), force=force, inputs=[src])}, {}


def detect_files(src):
    """Which green convention a normal map's pixels point to
    (:func:`bumpkit.maps.integrability.detect_convention`), beside what its ``bumpkit:normals``
    record says. Returns ``({}, summary)``: ``verdict``, ``evidence``, ``recorded`` (or None)
    and ``disagrees`` (the record names the other convention than a clear verdict)."""
    image, record = read_normal_map(src)
    check_normal_map(image, str(src))
    verdict, evidence = detect_convention(image)
    recorded = (record or {}).get("convention")
    disagrees = recorded is not None and verdict in ("opengl", "directx") and recorded != verdict
    return {}, {"verdict": verdict, "evidence": evidence, "recorded": recorded, "disagrees": disagrees}

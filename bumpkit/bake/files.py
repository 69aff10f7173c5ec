"""The high-poly bake at the file level: read LOW, HIGH (and a cage), bake, write the maps.

Maps go into one output directory, one image each (``normal``, ``object_normal``,
``ao``, ``height``), 8/16-bit PNG or, for 32 bits, float EXR, plus ``bake.json`` with
what a renderer needs to use them (the height range, the ray distances, the
conventions) and what the bake saw (rays, misses, overlaps). Optionally the low-poly
is written as glTF with the tangents the maps were baked in, the normal map as its
``normalTexture`` and AO as its ``occlusionTexture``.

Everything that can be refused is checked before the work; the outputs (maps, glTF, cage,
bake.json) are written into one :class:`~bumpkit.io.outputs.OutputSet` and published together
at the end, so a failure or a signal at any point leaves none of them (nor the output folder,
when the bake would have made it).
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from .. import _native
from ..errors import InputError, OutputError
from ..io.gltf_write import write_glb
from ..conventions import DEFAULT_CONVENTION
from ..io.images import encode_png, quantise, write_image
from ..io.jsontext import json_bytes
from ..io.mapmeta import KEY, encode_record, png_with_text
from ..io.meshio import load_mesh
from ..io.outputs import OutputSet, check_output, write_bytes_atomic
from ..maps.normal_utils import flip_green
from ..maps.normalmap import encode_normals
from ..maps.colour import linear_to_srgb
from .highpoly import DEFAULTS, BakeOptions, BakeResult, bake_maps, low_udim_tiles

#: file stem of each map in the output directory
MAP_FILES = {"normal": "normal", "object-normal": "object_normal", "ao": "ao", "height": "height",
             "curvature": "curvature", "thickness": "thickness", "position": "position",
             "bent-normal": "bent_normal", "id": "id", "vertex-color": "vertex_color", "base-color": "base_color"}
#: maps written with at least 16 bits (a position map's 8 bits are 1/255 of the box)
MIN_BITS = {"position": 16}
REPORT_FILE = "bake.json"


def map_suffix(bits: int) -> str:
    return ".exr" if bits == 32 else ".png"


#: file-name patterns: ``<map>`` is the map's file stem, ``<UDIM>`` the tile number
DEFAULT_NAME, DEFAULT_UDIM_NAME = "<map>", "<map>.<UDIM>"


def check_name(pattern: str, udim: bool) -> str:
    """A file-name pattern for the maps: it names each map (``<map>``), and each tile of a UDIM
    layout (``<UDIM>``); no folders. OutputError otherwise."""
    if "<map>" not in pattern:
        raise OutputError(f"map name pattern {pattern!r}: needs <map> (each map gets its own file)")
    if udim and "<UDIM>" not in pattern:
        raise OutputError(f"map name pattern {pattern!r}: LOW's charts lie in several UDIM tiles; the "
                          "pattern needs <UDIM> (one file per tile)")
    if "/" in pattern or "\\" in pattern or pattern.strip(".") == "":
        raise OutputError(f"map name pattern {pattern!r}: a file name in the output directory, no folders")
    return pattern


def output_paths(out_dir, options: BakeOptions, udim: int | None = None, name: str | None = None) -> dict[str, Path]:
    """map name (and "report") -> the file it is written to: ``name`` with ``<map>`` the map's stem
    and ``<UDIM>`` the tile (default ``<map>``, for a UDIM tile ``<map>.<UDIM>``: ``normal.1001.png``)."""
    out_dir = Path(out_dir)
    pattern = name or (DEFAULT_UDIM_NAME if udim is not None else DEFAULT_NAME)
    stem = (lambda m: pattern.replace("<map>", MAP_FILES[m]).replace("<UDIM>", str(udim)))  # noqa: E731
    paths = {m: out_dir / (stem(m) + map_suffix(options.bits)) for m in options.maps}
    paths["report"] = out_dir / REPORT_FILE
    return paths


def map_images(result: BakeResult, bits: int | None = None) -> dict[str, np.ndarray]:
    """The maps as images to write: normals encoded ((n + 1) / 2), AO as is, height as
    (h - lo) / (hi - lo) over :attr:`BakeResult.height_range` (8/16 bits) or the raw signed
    distance (32 bits, float)."""
    bits = result.options.bits if bits is None else bits
    out = {}
    if result.normal is not None:
        out["normal"] = encode_normals(result.normal, bits)
    if result.object_normal is not None:
        out["object-normal"] = encode_normals(result.object_normal, bits)
    if result.ao is not None:
        out["ao"] = quantise(np.clip(result.ao, 0.0, 1.0), bits)
    for name, values in result.extra.items():
        b = max(bits, MIN_BITS.get(name, 8))
        if name == "bent-normal":
            out[name] = encode_normals(values, b)
        elif name in ("vertex-color", "base-color") and b != 32:
            # COLOR_0 is linear; a colour texture is sRGB
            out[name] = quantise(np.clip(linear_to_srgb(np.clip(values, 0.0, 1.0)), 0.0, 1.0), b)
        else:
            out[name] = quantise(np.clip(values, 0.0, 1.0), b)
    if result.height is not None:
        if bits == 32:
            out["height"] = result.height.astype(np.float32)
        else:
            lo, hi = result.height_range
            span = hi - lo
            h = (result.height - lo) / span if span > 0 else np.zeros_like(result.height)
            out["height"] = quantise(np.clip(h, 0.0, 1.0), bits)
    return out


def report(result: BakeResult, **extra) -> dict:
    """bake.json: how to read the maps and what the bake saw."""
    o = result.options
    lo, hi = result.height_range
    return {
        "maps": list(o.maps), "size": o.size, "samples": o.samples, "bits": o.bits,
        "convention": o.convention, "tangents": o.tangents,
        "tangent_space": "MikkTSpace per-pixel: B = w cross(N, T) with interpolated unnormalised T, N; "
                         "n = normalize(x T + y B + z N)",
        "ray_front": result.ray_front, "ray_back": result.ray_back,
        "height_range": [lo, hi],
        "height_encoding": ("signed distance along the ray, positive outwards" if o.bits == 32 else
                            "value v in [0, 1] stands for height_range[0] + v * (height_range[1] - height_range[0])"),
        "ao_distance": result.ao_distance if "ao" in o.maps else None,
        "ao_rays": o.ao_rays if "ao" in o.maps else None,
        "ao_include_low": o.ao_include_low if "ao" in o.maps else None,
        "padding": o.padding,
        "rays": result.rays, "missed_rays": result.missed_rays, "missed_texels": result.missed_texels,
        "baked_texels": int(result.baked.sum()), "overlapping_texels": result.overlapping_texels,
        "object_normal_space": result.object_space if "object-normal" in o.maps else None,
        "projection": o.projection, "cage_offset": o.cage_offset, "cage_share": o.cage_share,
        "groups": list(result.groups),
        "position_box": result.position_box, "curvature_distance": result.curvature_distance,
        "thickness_distance": result.thickness_distance, "id_parts": list(result.id_parts) or None,
        "seconds": round(result.seconds, 3), "warnings": list(result.warnings), "notes": list(result.notes),
        **extra,
    }


def normal_map_record(result: BakeResult, convention: str | None = None) -> str:
    """The ``bumpkit:normals`` record (:mod:`bumpkit.io.mapmeta`) of a baked tangent-space normal
    map: its convention and size, so that ``verify`` reads it as it was baked."""
    o = result.options
    return encode_record({"source": "bake", "convention": convention or o.convention, "width": o.size,
                          "height": o.size})


def _write_maps(jobs, *, force: bool, inputs, threads: int | None) -> None:
    """:func:`write_image` for each (path, image, metadata) of ``jobs``, on up to ``threads``
    threads at once (default: this process's share of the CPUs): the PNG and EXR encoders let
    go of the GIL, and a bake's maps are independent files. The first error is raised once the
    writes under way have stopped; those not yet begun are dropped."""
    workers = max(1, min(len(jobs), int(threads or 0) or _native.threads()))
    if workers == 1:
        for path, image, meta in jobs:
            write_image(path, image, force=force, inputs=inputs, metadata=meta)
        return
    pool = ThreadPoolExecutor(workers)
    try:
        for job in [pool.submit(write_image, path, image, force=force, inputs=inputs, metadata=meta)
                    for path, image, meta in jobs]:
            job.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _load(path, what: str, allow_external: bool = False):

    mesh = load_mesh(path, allow_external=allow_external)
    if not mesh.primitives or mesh.n_triangles == 0:
        raise InputError(f"{path}: {what} mesh is empty (no triangles)")
    return mesh


def bake_files(low_path, high_path, out_dir, options: BakeOptions = DEFAULTS, *, cage_path=None,
               glb=None, force: bool = False, progress=None, threads: int | None = None,
               allow_external: bool = False, write_cage=None, name: str | None = None):
    """Bake HIGH onto LOW's UVs and write the maps (and optionally the low-poly as glTF).

    Parameters
    ----------
    low_path, high_path : mesh files (any format :func:`bumpkit.io.meshio.load_mesh` reads)
    out_dir : directory for the maps and bake.json (created if missing)
    options : BakeOptions
    cage_path : mesh file with LOW's vertices and triangles, optional
    glb : .glb/.gltf path for the low-poly with tangents, normalTexture and occlusionTexture,
        keeping LOW's materials (and, for a glTF LOW, its scene and other data)
    force : overwrite existing outputs
    progress : callable(done_rows, total_rows), optional: texel rows baked
    allow_external : let the meshes refer to files outside their folders (:mod:`bumpkit.io.uris`)
    name : the maps' file-name pattern (:func:`check_name`; ``<map>``, ``<UDIM>``), default
        ``<map>`` (``<map>.<UDIM>`` for a UDIM layout)
    write_cage : .glb/.gltf path for the automatic cage (``options.cage_offset`` or ``cage_share``):
        LOW's primitives and scene with the cage's positions, a file ``cage_path`` takes back

    Returns
    -------
    (BakeResult, dict name -> written Path); for a UDIM layout (LOW's charts in several tiles,
    :func:`bumpkit.bake.highpoly.low_udim_tiles`), ({tile: BakeResult}, dict "name.tile" -> Path):
    one image per tile and map, and one bake.json with a report per tile
    """

    low_path, high_path = Path(low_path), Path(high_path)
    out_dir = Path(out_dir)
    inputs = [low_path, high_path] + ([Path(cage_path)] if cage_path else [])
    if out_dir.exists() and not out_dir.is_dir():
        raise OutputError(f"{out_dir}: exists and is not a directory")
    if name is not None:
        check_name(name, udim=False)
    paths = output_paths(out_dir, options, name=name if name is None or "<UDIM>" not in name else None)
    if out_dir.is_dir():
        for p in paths.values():
            check_output(p, force=force, inputs=inputs)
    if glb is not None:
        glb = Path(glb)
        if glb.suffix.lower() not in (".glb", ".gltf"):
            raise OutputError(f"{glb}: glTF output must end in .glb or .gltf")
        if glb.parent.resolve() == out_dir.resolve() and glb.name in {p.name for p in paths.values()}:
            raise OutputError(f"{glb}: names one of the maps")
        if out_dir.is_dir() or glb.parent.resolve() != out_dir.resolve():  # else made with out_dir
            check_output(glb, force=force, inputs=inputs)
    if write_cage is not None:
        write_cage = Path(write_cage)
        if options.cage_offset is None and options.cage_share is None:
            raise InputError(f"{write_cage}: there is no automatic cage to write (give a cage offset)",
                             option="cage-offset", advice="D or P% to push a cage out along LOW's normals")
        if write_cage.suffix.lower() not in (".glb", ".gltf"):
            raise OutputError(f"{write_cage}: the cage is written as glTF: the name must end in .glb or .gltf")
        taken = {p.resolve() for p in paths.values()} | ({glb.resolve()} if glb is not None else set())
        if write_cage.resolve() in taken:
            raise OutputError(f"{write_cage}: names another output of the bake")
        check_output(write_cage, force=force, inputs=inputs)
    low = _load(low_path, "LOW", allow_external)
    high = _load(high_path, "HIGH", allow_external)
    cage = _load(cage_path, "cage", allow_external) if cage_path else None
    tiles = low_udim_tiles(low)
    if tiles:
        check_name(name or DEFAULT_UDIM_NAME, udim=True)
        return _bake_udim(low, high, cage, tiles, out_dir, options, force=force, progress=progress, name=name,
                          threads=threads, inputs=inputs, glb=glb, write_cage=write_cage,
                          paths={"low": str(low_path), "high": str(high_path),
                                 "cage": str(cage_path) if cage_path else None})
    if name is not None and "<UDIM>" in name:
        raise OutputError(f"map name pattern {name!r}: LOW's charts lie in one tile, there is no <UDIM> to name")
    result = bake_maps(low, high, options, cage=cage, progress=progress, threads=threads)
    images = map_images(result)
    written = {}
    with OutputSet(force=force, inputs=inputs) as outputs:
        if glb is not None:
            # LOW's own file is the template: its materials (the baked maps added to them), scene
            # and other data stay, as `bumpkit tangents` keeps them
            prims = list(result.low)
            normal = occlusion = None
            if result.normal is not None:  # glTF images are PNG: a float map goes in at 16 bits
                pixels = images["normal"] if options.bits != 32 else encode_normals(result.normal, 16)
                if options.convention != DEFAULT_CONVENTION:
                    # glTF 2.0 (3.9.3) defines normalTexture in the OpenGL convention, whatever the files are
                    pixels = flip_green(pixels)
                normal = png_with_text(encode_png(pixels), {KEY: normal_map_record(result, DEFAULT_CONVENTION)})
                if options.convention != DEFAULT_CONVENTION:
                    result.notes.append(f"{glb.name}: its normalTexture is the normal map in the OpenGL "
                                        f"convention, as glTF defines it (the map files are {options.convention})")
            if result.ao is not None:
                occlusion = encode_png(images["ao"] if options.bits != 32 else quantise(result.ao, 16))
            write_glb(outputs.stage(glb), prims, normal_map=normal, occlusion_map=occlusion, force=force,
                      inputs=inputs, source=low)
            written["glb"] = glb
        if write_cage is not None:
            write_glb(outputs.stage(write_cage), result.cage, force=force, inputs=inputs, source=low)
            written["cage"] = write_cage
        jobs = []
        for name, image in images.items():
            meta = {KEY: normal_map_record(result)} if name == "normal" else None
            jobs.append((outputs.stage(paths[name]), image, meta))
            written[name] = paths[name]
        _write_maps(jobs, force=force, inputs=inputs, threads=threads)
        data = report(result, low=str(low_path), high=str(high_path), cage=str(cage_path) if cage_path else None,
                      files={k: os.fspath(v) for k, v in written.items()})
        write_bytes_atomic(outputs.stage(paths["report"]), json_bytes(data, where=str(paths["report"])),
                           force=force, inputs=inputs)
        written["report"] = paths["report"]
    return result, written


def _bake_udim(low, high, cage, tiles, out_dir: Path, options: BakeOptions, *, force, progress, threads, inputs,
               glb, write_cage, paths, name=None):
    """Each UDIM tile baked on its own (its charts only, padded on their own) and written as
    ``<map>.<tile>``; one bake.json with every tile's report."""
    if glb is not None:
        raise OutputError(f"{glb}: LOW's charts lie in the UDIM tiles {tiles[0]} .. {tiles[-1]}; a glTF "
                          "material holds one texture per map (write the tiles' maps only)")
    if write_cage is not None:
        raise OutputError(f"{write_cage}: write the cage of a UDIM layout from a bake of one tile")
    tile_paths = {t: output_paths(out_dir, options, t, name) for t in tiles}
    report_path = output_paths(out_dir, options)["report"]
    if out_dir.is_dir():
        for p in [report_path] + [p for t in tiles for k, p in tile_paths[t].items() if k != "report"]:
            check_output(p, force=force, inputs=inputs)
    results = {t: bake_maps(low, high, options, cage=cage, progress=progress, threads=threads, udim=t)
               for t in tiles}
    written = {}
    with OutputSet(force=force, inputs=inputs) as outputs:
        for t, result in results.items():  # a tile's images at a time
            jobs = []
            for name, image in map_images(result).items():
                meta = {KEY: normal_map_record(result)} if name == "normal" else None
                jobs.append((outputs.stage(tile_paths[t][name]), image, meta))
                written[f"{name}.{t}"] = tile_paths[t][name]
            _write_maps(jobs, force=force, inputs=inputs, threads=threads)
        data = {"udim": tiles, **paths, "name_pattern": (name or DEFAULT_UDIM_NAME) + map_suffix(options.bits),
                "tiles": {str(t): report(r) for t, r in results.items()},
                "files": {k: os.fspath(v) for k, v in written.items()}}
        write_bytes_atomic(outputs.stage(report_path), json_bytes(data, where=str(report_path)),
                           force=force, inputs=inputs)
        written["report"] = report_path
    return results, written

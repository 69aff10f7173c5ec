"""``run_verification``: a mesh file and its maps -> the verification report (and its files).

Reads the mesh's scene (every instance, in world space), picks the normal map, its
strength and the height (:mod:`bumpkit.verify.sources`), runs
:func:`bumpkit.verify.height_check.verify_mesh` and writes ``report.json`` and
``contact_sheet.png``.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.images import read_image
from ..io.meshio import load_mesh
from ..maps.integrability import MIN_REGION_TEXELS, detect_convention
from ..maps.normalmap_options import NormalMapOptions, recorded_strength
from ..io.outputs import check_output
from ..mesh.model import MeshArrays
from ..mesh.tangents.primitive import primitive_tangents
from ..mesh.scene import scene_placements
from ..render.defaults import DEFAULT_THRESHOLD_DEG, DEFAULT_VERIFY_SIZE, DEFAULT_VERIFY_VIEWS
from ..render.displace import texels_per_unit
from ..render.materials import Material
from ..render.prepare import prepare_primitive
from ..io.jsontext import json_safe
from .height_check import report_dict, verify_mesh
from .relief import chart_mask
from .report_files import write_report_folder
from .sources import (displacement_scale, fit_slope, integrated_height, mesh_normal_texture,
                      read_normal_map, record_height)


def run_verification(mesh_path, height_path=None, *, normal_map=None, convention=None, scale=None,
                     options: NormalMapOptions | None = None, tangents="file", n_views=DEFAULT_VERIFY_VIEWS,
                     size=(DEFAULT_VERIFY_SIZE,) * 2,
                     threshold=DEFAULT_THRESHOLD_DEG, report_dir=None, force=False, progress=None,
                     allow_external=False) -> dict:
    """Load, verify the mesh's scene, write report.json + contact_sheet.png; return the report.

    The normal map checked is ``normal_map`` (a file), else the mesh's glTF normal texture,
    else one made from the height. Its strength comes from ``options`` (the
    :class:`~bumpkit.maps.normalmap_options.NormalMapOptions` it was made with, as ``bumpkit
    normals`` takes them; only its strength fields matter here), else from the options
    recorded in the map, else from a fit (see
    :mod:`bumpkit.verify.sources`); ``scale`` overrides the resulting displacement.
    Without ``height_path`` the map is integrated into the height. Instances of the
    file's scene are verified in world space. ``progress`` is called as
    ``progress(views_done, n_views)`` (:mod:`bumpkit.progress`); ``allow_external`` lets the mesh
    refer to files outside its folder (:mod:`bumpkit.io.uris`)."""
    mesh_path = Path(mesh_path)
    height_path = Path(height_path) if height_path is not None else None
    inputs = [mesh_path] + ([height_path] if height_path else []) + ([Path(normal_map)] if normal_map else [])
    if report_dir is not None:
        report_dir = Path(report_dir)
        if report_dir.exists() and not report_dir.is_dir():
            raise InputError(f"{report_dir}: exists and is not a directory")
        if report_dir.is_dir():  # created only when the report is written: no output on refusal
            for name in ("report.json", "contact_sheet.png"):
                check_output(report_dir / name, force=force, inputs=inputs)
    mesh_file = load_mesh(mesh_path, allow_external=allow_external)
    notices: list[str] = []
    tex_coord, map_label, record = 0, "generated from the height", None
    if normal_map is not None:
        nmap, record = read_normal_map(normal_map)
        map_label = str(normal_map)
        map_convention = convention or (record or {}).get("convention") or "opengl"
    else:
        found = mesh_normal_texture(mesh_file)
        nmap = None if found is None else found["image"]
        map_convention = convention or "opengl"
        if found is not None:
            record, tex_coord, map_label = found["record"], found["tex_coord"], found["label"]
            if record and record.get("convention", "opengl") != "opengl" and convention is None:
                notices.append(f"{map_label}: made with the {record['convention']} convention, but glTF "
                               "normal textures are opengl; checked as glTF reads it")
    k, strength_source = None, None
    if height_path is None:
        if nmap is None:
            raise InputError(f"{mesh_path}: nothing to verify: no height map given and no normal map "
                             "(none in the mesh's material, none given)")
        height, k, mean_slope = integrated_height(nmap, map_convention)
        strength_source = "integrated from the normal map"
        notices.append(f"no height map: the relief is integrated from the normal map (its mean slope, "
                       f"{mean_slope:.2f} deg, cannot be a tileable height and is left out); this checks the "
                       "tangent frames and green convention, not that the relief is the intended one")
    else:
        height = record_height(read_image(height_path), record)
        if nmap is not None:
            k = None if options is None else options.check(nmap.shape[1]).slope_per_texel(nmap.shape[1])
            strength_source = "options"
            if k is None and recorded_strength(record):
                k = NormalMapOptions.from_record(record).slope_per_texel(record.get("width", nmap.shape[1]))
                strength_source = "recorded in the normal map"
            if k is None:
                k, strength_source = fit_slope(nmap, height), "fitted to the map's x slopes"
                notices.append(f"{map_label}: its strength is not recorded; fitted slope factor "
                               f"{k if k is not None else float('nan'):.4g} per texel from its x slopes "
                               "(pass height_range and texel_size as the map was made to check it)")
            if k is None:
                raise InputError(f"{map_label}: cannot tell the strength the normal map was made with; "
                                 "pass height_range and texel_size (or texture_size) as it was made")
    placed = {inst.primitive for inst in mesh_file.instances}
    prepared = []
    for i, prim in enumerate(mesh_file.primitives):
        if i not in placed:  # not drawn by the scene: nothing to verify
            prepared.append(MeshArrays(prim.positions, prim.triangles))
            continue
        where = f"{mesh_path}" + (f" primitive {i}" if len(mesh_file.primitives) > 1 else "")
        if tex_coord == 1:
            if prim.uvs1 is None:
                raise InputError(f"{where}: the normal texture uses TEXCOORD_1, which the mesh lacks")
            prim = replace(prim, uvs=prim.uvs1, tangents=None)  # frames follow the map's UV set
            notices.append(f"{where}: the normal texture uses TEXCOORD_1; tangents computed on it")
        if tangents != "file":
            prim, _ = primitive_tangents(prim, method=tangents, allow_unwrap=False, where=where)
            notices.append(f"{where}: tangents recomputed with {tangents}")
        arrays, lines = prepare_primitive(prim, Material(), where=where, need_tangents=True)
        notices.extend(lines)
        prepared.append(arrays)
    if not placed:
        raise InputError(f"{mesh_path}: its scene places no mesh (nothing to verify)")
    scene = scene_placements(mesh_file, primitives=prepared, where=str(mesh_path))
    arrays = scene.arrays.mesh_arrays()  # each distinct mesh once; verify_mesh draws every placement
    if scale is None and k is not None:
        tpu = texels_per_unit(arrays.positions, arrays.uvs, arrays.triangles, np.shape(height),
                              scene.triangle_weights)
        scale = displacement_scale(k, tpu, np.shape(height), np.shape(nmap))
    result = verify_mesh(scene, height, normal_map=nmap, convention=map_convention, scale=scale,
                         n_views=n_views, size=size, threshold=threshold, where=str(mesh_path),
                         progress=progress)
    bound = result.relief or {}
    if bound.get("bounded_area_share", 0) > 0:
        notices.append(f"{mesh_path}: the UV layout's texel size varies {bound['texel_size_ratio']:.0f}x; where the "
                       f"relief the map stands for would rise above {bound['max_relief_fraction']:.0%} of the mesh's "
                       f"size ({bound['bounded_area_share']:.1%} of the surface) the map cannot be represented "
                       "as its relief: the reference is bounded there and those pixels are left out")
    integrability = None
    if height_path is None:  # the relief is the map's own: whether it is a height's at all is the check
        integrability = _integrability(nmap, arrays, map_convention, map_label, notices)
    report = json_safe(report_dict(result, mesh=str(mesh_path),
                         height=str(height_path) if height_path else "integrated from the normal map",
                         normal_map=map_label, convention=map_convention, tangents=tangents,
                         strength={"slope_per_texel": k, "source": strength_source or "default tilt"},
                         size=list(size), notices=notices))
    verdict = "PASS" if report["passed"] else "FAIL"
    if integrability is not None:
        report["integrability"] = json_safe(integrability)
        if verdict == "PASS" and integrability["verdict"] != map_convention:
            verdict = "cannot tell" if integrability["verdict"] == "cannot tell" else "FAIL"
    report["verdict"], report["passed"] = verdict, verdict == "PASS"
    if report_dir is not None:
        write_report_folder(report_dir, result, report, force=force, inputs=inputs)
    return report


def _integrability(nmap, arrays, convention: str, label: str, notices: list) -> dict:
    """:func:`bumpkit.maps.integrability.detect_convention` over the map's charts (away from UV
    stretch), with a notice for a verdict other than ``convention``."""
    mask = chart_mask(arrays.positions, arrays.uvs, arrays.triangles, np.shape(nmap))
    verdict, evidence = detect_convention(nmap[..., :3], mask if mask.sum() >= MIN_REGION_TEXELS else None)
    curls = f"curl {evidence['curl_opengl']:.2f} as opengl, {evidence['curl_directx']:.2f} as directx"
    if verdict == "mixed":
        notices.append(f"{label}: its conventions are inconsistent: {evidence['reason']}")
    elif verdict == "cannot tell":
        notices.append(f"{label}: cannot tell its green convention from the map alone ({evidence['reason']}); "
                       "give --height to check it")
    elif verdict != convention:
        notices.append(f"{label}: read as {convention} it is not the normal map of any height ({curls}); "
                       f"it reads as {verdict}")
    return {"verdict": verdict, "checked_as": convention, **evidence}

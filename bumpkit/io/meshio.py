"""Mesh input: OBJ, PLY, STL, glTF/GLB -> triangle primitives with per-vertex attributes.

Every format ends up as a :class:`MeshFile` holding one :class:`Primitive` per
triangle mesh (an OBJ object or material group, a glTF mesh primitive). Vertices
are what the file defines: OBJ corners that differ in position, UV or normal
index are different vertices, so UV seams and file normals survive (trimesh is
used with ``process=False``, which keeps them; its default merges vertices).

UVs are stored v-up (see :mod:`bumpkit.conventions`); the glTF reader flips them.
Bad input raises :class:`~bumpkit.errors.InputError` naming the file and the
problem; degenerate geometry is not bad input.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np

from ..errors import BumpkitWarning, InputError
from ..mesh.model import FileMaterial, MeshFile, Primitive, validate_primitive
from .gltf_read import read_gltf
from .images import current_pixel_limit, quiet_decoders
from .pillowlimit import pillow_pixel_limit
from .obj import read_obj_fast
from .uris import trimesh_resolver

#: Suffixes load_mesh understands, and the reader used for each.
MESH_SUFFIXES = (".obj", ".ply", ".stl", ".glb", ".gltf")


def load_mesh(path: str | os.PathLike, *, allow_external: bool = False) -> MeshFile:
    """Read a mesh file into triangle primitives.

    Parameters
    ----------
    path : OBJ, PLY, STL, glTF (.gltf) or GLB (.glb) file.
    allow_external : let the file refer to files outside its folder (glTF buffers and
        images, OBJ material libraries and textures); see :mod:`bumpkit.io.uris`.

    Returns
    -------
    MeshFile
        One primitive per triangle mesh; quads and n-gons are triangulated.

    Raises
    ------
    InputError
        Missing, unreadable, unsupported or corrupt file; no triangles (empty
        mesh, point cloud, lines only); NaN/Inf positions, normals or UVs; face
        indices out of range; a referenced file outside the file's folder (without
        ``allow_external``), not a regular file, or over the size limit.
    """
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: file not found")
    if path.is_dir():
        raise InputError(f"{path}: is a directory, not a mesh file")
    if not os.access(path, os.R_OK):
        raise InputError(f"{path}: permission denied")
    suffix = path.suffix.lower()
    if suffix not in MESH_SUFFIXES:
        raise InputError(f"{path}: unsupported mesh format {suffix or '(no suffix)'!r} "
                         f"(supported: {', '.join(MESH_SUFFIXES)})")
    if path.stat().st_size == 0:
        raise InputError(f"{path}: file is empty")
    if suffix in (".glb", ".gltf"):
        mesh = read_gltf(path, allow_external=allow_external)
    elif suffix == ".obj":
        mesh = read_obj_fast(path)
        if mesh is None:  # features the fast reader leaves to trimesh (materials, groups, ...)
            mesh = _load_trimesh(path, "obj", allow_external)
    else:
        mesh = _load_trimesh(path, suffix[1:])
    for i, prim in enumerate(mesh.primitives):
        validate_primitive(prim, where=_where(path, mesh, i))
    return mesh


def _where(path: Path, mesh: MeshFile, i: int) -> str:
    if len(mesh.primitives) == 1:
        return str(path)
    name = mesh.primitives[i].name
    return f"{path} (mesh {i}{f' {name!r}' if name else ''})"


# --------------------------------------------------------------------------- trimesh

def _load_trimesh(path: Path, fmt: str, allow_external: bool = False) -> MeshFile:
    import trimesh

    # files the mesh names (material library, textures), under the URI policy
    resolver = trimesh_resolver(path, allow_external=allow_external)
    try:
        # process=False: keep the file's vertices (UV seams, normals) unmerged
        # trimesh decodes referenced textures with Pillow: under bumpkit's pixel limit
        with quiet_decoders(), pillow_pixel_limit(current_pixel_limit()) as refused:
            loaded = trimesh.load(str(path), file_type=fmt, process=False, resolver=resolver)
    except (IndexError, ValueError) as exc:
        message = str(exc)
        if "out of bounds" in message or "index" in message.lower():
            raise InputError(f"{path}: face indices out of range ({message})") from None
        raise InputError(f"{path}: cannot read {fmt.upper()} file: {message}") from None
    except Exception as exc:  # trimesh raises many types on corrupt files
        raise InputError(f"{path}: cannot read {fmt.upper()} file: {type(exc).__name__}: {exc}") from None
    if resolver.refused:
        raise resolver.refused[0]

    if refused:  # trimesh went on without the texture: refuse as read_image would
        err = refused[0]
        raise InputError(f"{path}: texture {err.problem}", option=err.option, value=err.value,
                         advice=err.advice)
    if isinstance(loaded, trimesh.Scene):
        geoms = list(loaded.geometry.items())
    else:
        geoms = [(path.stem, loaded)]
    meshes = [(name, g) for name, g in geoms if isinstance(g, trimesh.Trimesh) and len(g.faces)]
    if not meshes:
        if any(isinstance(g, trimesh.PointCloud) for _, g in geoms):
            raise InputError(f"{path}: point cloud (vertices but no faces); a triangle mesh is needed")
        if any(len(getattr(g, "vertices", ())) for _, g in geoms):
            raise InputError(f"{path}: no triangles (only points or lines)")
        raise InputError(f"{path}: empty mesh or not a {fmt.upper()} file (no triangles found)")
    _warn_missing(path, resolver)
    textures: dict = {}  # one decode and encoding per distinct texture file, whatever shares it
    return MeshFile(path=path, format=fmt, primitives=[_from_trimesh(name, m, textures) for name, m in meshes])


def _from_trimesh(name: str, mesh, textures: dict | None = None) -> Primitive:
    positions = np.asarray(mesh.vertices, dtype=np.float32)
    triangles = np.asarray(mesh.faces, dtype=np.int64)
    n = positions.shape[0]
    # file normals live in trimesh's cache when the loader was given them; reading
    # mesh.vertex_normals would instead compute area-weighted ones
    normals = mesh._cache.cache.get("vertex_normals")
    normals = None if normals is None or len(normals) != n else np.asarray(normals, dtype=np.float32)
    uvs = colors = None
    material = None
    visual = mesh.visual
    if visual is not None and visual.kind == "texture":
        uv = getattr(visual, "uv", None)
        if uv is not None and len(uv) == n:
            uvs = np.asarray(uv, dtype=np.float32)[:, :2].copy()
        # vertex colours beside UVs: trimesh keeps them on the visual (OBJ) or the mesh (PLY)
        vc = visual.vertex_attributes.get("color") if hasattr(visual, "vertex_attributes") else None
        if vc is None:
            vc = getattr(mesh, "vertex_attributes", {}).get("color")
        if vc is not None and len(vc) == n:
            colors = _colors_to_float(np.asarray(vc))
        material = _material_from_trimesh(getattr(visual, "material", None), textures)
    elif visual is not None and visual.kind == "vertex":
        colors = _colors_to_float(np.asarray(visual.vertex_colors))
    return Primitive(positions=positions, triangles=triangles.astype(np.int32), normals=normals,
                     uvs=uvs, colors=colors, name=str(name), material=material)


def _warn_missing(path: Path, resolver) -> None:
    """One warning per file the mesh names that is not there, saying what it costs."""
    for kind, name in dict.fromkeys(resolver.missing):
        if kind == "material library":
            what = (f"material library {name!r}: not found; its materials are not used "
                    "(the mesh gets the default material)")
        else:
            what = f"texture {name!r}: not found; its material is left untextured"
        warnings.warn(f"{path}: {what}", BumpkitWarning, stacklevel=4)


def _colors_to_float(c: np.ndarray) -> np.ndarray:
    c = c.astype(np.float32) / (255.0 if c.dtype.kind in "ui" else 1.0)
    if c.shape[1] == 3:
        c = np.concatenate([c, np.ones((len(c), 1), np.float32)], axis=1)
    return np.clip(c[:, :4], 0.0, 1.0)


def _texture_key(image):
    """What identifies a texture trimesh opened: the file's bytes (trimesh opens each material's
    ``map_Kd`` separately, so 60 materials naming one file are 60 lazy images of the same bytes)."""
    import hashlib

    fp = getattr(image, "fp", None)
    raw = fp.getvalue() if hasattr(fp, "getvalue") else None
    if raw is not None:
        return hashlib.sha256(raw).digest()
    return id(image)


def _material_from_trimesh(mat, textures: dict | None = None) -> FileMaterial | None:
    """Base colour and its texture from an OBJ/PLY material, encoded as PNG.

    ``textures`` (texture key -> PNG bytes) is shared by one file's materials: a texture
    file that many materials name is decoded and encoded once, and they hold the same bytes.

    None for trimesh's stand-in material: without a readable material library trimesh
    gives a mesh with UVs a generated 2x2 grey texture, which no file holds (an image
    decoded from a file has a ``format``; a generated one has none).
    """
    if mat is None:
        return None
    import io

    image = getattr(mat, "image", None) or getattr(mat, "baseColorTexture", None)
    if image is not None and getattr(image, "format", None) is None:
        return None
    factor = getattr(mat, "diffuse", None)
    if factor is None:
        factor = getattr(mat, "baseColorFactor", None)
    out = FileMaterial(name=str(getattr(mat, "name", "") or ""))
    # with a map_Kd texture, OBJ importers (Blender's among them) use the texture alone
    if image is None and factor is not None and len(factor) >= 3:
        f = np.asarray(factor, dtype=np.float64)
        f = f / 255.0 if f.max() > 1.0 else f
        out.base_color_factor = tuple(float(x) for x in (*f[:3], f[3] if len(f) > 3 else 1.0))
    key = _texture_key(image) if image is not None else None
    if textures is not None and key in textures:
        out.base_color_texture = textures[key]
    elif image is not None:
        buf = io.BytesIO()
        try:  # trimesh opened the texture lazily: this decodes it
            with quiet_decoders(), pillow_pixel_limit(current_pixel_limit()):
                image.save(buf, format="PNG")
        except Exception as exc:  # Pillow raises assorted errors on corrupt images
            name = getattr(image, "filename", "") or "texture"
            raise InputError(f"{name}: truncated or corrupt texture ({' '.join(str(exc).split())})") from None
        out.base_color_texture = buf.getvalue()
        if textures is not None:
            textures[key] = out.base_color_texture
    return out

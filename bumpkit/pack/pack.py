"""``pack_gltf``: a glTF file made ready for delivery, stage by stage.

Read the file (:func:`bumpkit.io.meshio.load_mesh`), rebuild its document with every image
embedded (:mod:`bumpkit.io.gltf_write`), re-encode its textures
(:func:`bumpkit.pack.textures.pack_textures`), quantise and compress its geometry
(:func:`bumpkit.pack.geometry.pack_geometry`), and lay the result out as GLB bytes. Nothing is
written here: :class:`PackResult` holds the bytes, the summary lines and the figures, and
:func:`write_packed` publishes them atomically.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError, OutputError
from ..io.gltf_read import READABLE_REQUIRED
from ..io.gltf_write import _build, _glb_parts
from ..io.meshio import load_mesh
from ..io.outputs import write_files_atomic
from .geometry import pack_geometry
from .options import PackOptions, check_options
from .textures import pack_textures


@dataclass
class PackResult:
    """What :func:`pack_gltf` made: the GLB, side files (BC5 normal maps), lines and figures."""

    glb: bytes
    side_files: dict = field(default_factory=dict)
    lines: list = field(default_factory=list)
    figures: dict = field(default_factory=dict)


def pack_gltf(mesh_file, options: PackOptions | None = None, *, allow_external: bool = False) -> PackResult:
    """Pack ``mesh_file`` (a path to .glb/.gltf, or a loaded :class:`~bumpkit.mesh.model.MeshFile`).

    Raises
    ------
    InputError
        Not glTF; required extensions packing does not read (named); what the stages refuse.
    """
    options = check_options(options or PackOptions())
    source = mesh_file
    if isinstance(mesh_file, (str, os.PathLike)):
        source = load_mesh(mesh_file, allow_external=allow_external)
    if source.document is None:
        raise InputError(f"{source.path}: pack reads glTF (.glb, .gltf); convert the mesh first "
                         "(e.g. `bumpkit tangents MESH -o MESH.glb`)")
    # the readers' one list (a MeshFile built elsewhere may not have passed it)
    unknown = sorted(set(source.document.extensionsRequired or []) - READABLE_REQUIRED)
    if unknown:
        raise InputError(f"{source.path}: requires extensions packing does not read: {', '.join(unknown)}")
    t0 = time.perf_counter()
    doc, packer = _build(source.primitives, source=source)
    doc, packer, lines, figures = pack_textures(doc, packer, source, options)
    t1 = time.perf_counter()
    doc, packer, geo_lines, geo_figures = pack_geometry(doc, packer, options)
    t2 = time.perf_counter()
    glb = b"".join(_glb_parts(doc, packer))
    side = figures.pop("side_files", {})
    figures.update(geometry=geo_figures, texture_seconds=round(t1 - t0, 3), geometry_seconds=round(t2 - t1, 3),
                   input_bytes=_size(source.path), output_bytes=len(glb))
    return PackResult(glb, side, lines + geo_lines, figures)


def _size(path) -> int | None:
    try:
        return Path(path).stat().st_size
    except (OSError, TypeError):
        return None


def side_file_paths(out: Path, result: PackResult) -> dict[Path, bytes]:
    """Where the side files go: beside ``out`` as ``OUT_NAME`` (e.g. ``helmet_normal1.bc5.ktx2``)."""
    return {out.with_name(f"{out.stem}_{name}"): data for name, data in result.side_files.items()}


def write_packed(out, result: PackResult, *, force: bool = False, inputs=()) -> list[Path]:
    """Write the GLB (and its side files) all or none, none replacing a file unless ``force``."""
    out = Path(out)
    if out.suffix.lower() != ".glb":
        raise OutputError(f"{out}: pack writes .glb")
    return write_files_atomic({out: result.glb, **side_file_paths(out, result)}, force=force, inputs=inputs)


def pack_written(path, options: PackOptions | None = None) -> PackResult:
    """Pack the .glb just written at ``path`` in place (``--pack`` of ``bumpkit tangents`` and
    ``bake --glb``): it is replaced atomically by its packed form, side files beside it; if packing
    fails the unpacked file is removed, so what is left is the asked-for output or nothing."""
    path = Path(path)
    try:
        if path.suffix.lower() != ".glb":
            raise OutputError(f"{path}: pack writes .glb")
        result = pack_gltf(path, options)
        write_packed(path, result, force=True)
    except BaseException:
        path.unlink(missing_ok=True)
        raise
    return result

"""Wavefront OBJ reading for the common v/vt/vn/f case, and OBJ writing.

Every OBJ, whatever its size, is read by compiled C passes
(:mod:`bumpkit.io.objparse`) over pieces of the file on all cores (trimesh's loader
spends most of its time in Python string handling; ``tools/bench_tangents_cli.py``
measures the difference), so a file gets the same answer whatever its size. The
reader handles ``v`` (optionally with RGB colours), ``vt``, ``vn``, ``f`` with any
of the ``a``, ``a/b``, ``a//c``, ``a/b/c`` forms, negative (relative) indices,
n-gons (fan-triangulated) and ignores ``o``, ``g``, ``s`` and comments, as trimesh
does by default. Numbers follow Python's ``float()`` (correctly rounded;
``0e99999`` is 0, ``1e999`` is inf); indices are 1-based or negative (counting
back), and an index 0 or one beyond the elements defined so far is an error,
however many digits it has: nothing wraps.

Files with materials (``mtllib``/``usemtl``), free-form geometry or lines are still
read and checked here (an index out of range is the same error), then left to
trimesh, which builds their material groups; so are files this grammar does not
cover (mixed face formats, ``v x y z w``, bytes it does not expect):
:func:`read_obj_fast` returns None. Which reader decides depends only on the
content, never on the size.

Vertices are the distinct (position, uv, normal) index triples the faces use,
so UV seams and normal creases survive, as with trimesh's ``process=False``.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..mesh.model import MeshFile, Primitive
from .objparse import index_vertices, parse_obj
from .outputs import atomic_output

_OK, _FALLBACK, _BAD_INDEX, _ZERO_INDEX = 0, 1, 2, 4


def read_obj_fast(path: str | Path, *, chunks: int | None = None):
    """Parse an OBJ with the compiled reader; None when trimesh should read it.

    Parameters
    ----------
    path : OBJ file.
    chunks : pieces parsed in parallel (default: one per MiB, at most 16); the
        result does not depend on it.

    Returns
    -------
    MeshFile or None
    """
    path = Path(path)
    size = path.stat().st_size
    if size == 0:
        return None  # nothing to map; trimesh reports the empty file

    if chunks is None:
        chunks = max(1, min(16, size >> 20))
    # parse straight from the page cache: no copy of a file that can be gigabytes
    buf = np.memmap(path, dtype=np.uint8, mode="r")
    status, pos, col, tex, nrm, tri_v, tri_t, tri_n, ncol = parse_obj(buf, int(chunks))
    del buf
    nv, nt, nn, ntri = len(pos), len(tex), len(nrm), len(tri_v)
    if status == _BAD_INDEX:
        raise InputError(f"{path}: face indices out of range ({nv} positions, {nt} UVs, {nn} normals)")
    if status == _ZERO_INDEX:
        raise InputError(f"{path}: face index 0 (OBJ indices start at 1, or count back from -1)")
    if status != _OK or ntri == 0 or ncol not in (0, nv):
        return None  # trimesh reports empty files / point clouds, and reads the rest
    has_t = bool(tri_t[0, 0] >= 0)
    has_n = bool(tri_n[0, 0] >= 0)
    # one output vertex per distinct (v, vt, vn) triple the faces use
    fv, ft, fn = tri_v.reshape(-1), tri_t.reshape(-1), tri_n.reshape(-1)
    inverse, first = index_vertices(fv, ft, fn, nv)
    triangles = inverse.reshape(-1, 3)
    vi = fv[first]
    prim = Primitive(positions=pos[vi], triangles=triangles, name=path.stem)
    if has_t:
        prim.uvs = tex[ft[first]]
    if has_n:
        prim.normals = nrm[fn[first]]
    if ncol:
        c = col[vi].astype(np.float32)
        c = c / 255.0 if c.max() > 1.0 else c  # trimesh's rule for 0-255 colours
        prim.colors = np.concatenate([np.clip(c, 0, 1), np.ones((len(c), 1), np.float32)], axis=1)
    return MeshFile(path=path, format="obj", primitives=[prim])


def write_obj(path, primitives, *, force: bool = False, inputs=()) -> Path:
    """Write primitives as one OBJ (v, vt, vn, f; one ``o`` per primitive), atomically.

    UVs are written v-up (OBJ's convention, the internal one). Colours, second
    UV sets and tangents have no standard OBJ form and are not written.
    """

    out = io.BytesIO()
    out.write(b"# written by bumpkit\n")
    base = 1
    for prim in primitives:
        out.write(f"o {prim.name or 'mesh'}\n".encode())
        np.savetxt(out, prim.positions, fmt="v %.9g %.9g %.9g")
        has_t = prim.uvs is not None
        has_n = prim.normals is not None
        if has_t:
            np.savetxt(out, prim.uvs, fmt="vt %.9g %.9g")
        if has_n:
            np.savetxt(out, prim.normals, fmt="vn %.9g %.9g %.9g")
        idx = prim.triangles.astype(np.int64) + base
        if has_t and has_n:
            cols, fmt = np.repeat(idx, 3, axis=1), "f %d/%d/%d %d/%d/%d %d/%d/%d"
        elif has_t:
            cols, fmt = np.repeat(idx, 2, axis=1), "f %d/%d %d/%d %d/%d"
        elif has_n:
            cols, fmt = np.repeat(idx, 2, axis=1), "f %d//%d %d//%d %d//%d"
        else:
            cols, fmt = idx, "f %d %d %d"
        np.savetxt(out, cols, fmt=fmt)
        base += prim.n_vertices
    with atomic_output(path, force=force, inputs=inputs) as tmp:
        tmp.write_bytes(out.getvalue())
    return Path(path)

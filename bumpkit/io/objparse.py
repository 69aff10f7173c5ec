"""Compiled kernels of the fast OBJ reader in :mod:`bumpkit.io.obj` (C, in ``bumpkit/csrc/objparse.c``).

The whole parse is one call into C: it splits the file into pieces, counts their
elements in parallel, sizes the arrays exactly and parses the pieces in parallel
into their own rows.
"""

import numpy as np

from .. import _native

_ROWS = ((np.float32, 3), (np.float32, 3), (np.float32, 2), (np.float32, 3),
         (np.int64, 3), (np.int64, 3), (np.int64, 3))  # pos, col, tex, nrm, tri_v, tri_t, tri_n


def parse_obj(buf, n_chunks):
    """Parse a whole OBJ in ``n_chunks`` pieces on all cores.

    A counting pass over the pieces (in parallel) sizes the arrays exactly and
    gives each piece the element counts before it; then the pieces are parsed in
    parallel into their own rows. The result equals one serial pass.

    Parameters
    ----------
    buf : (n,) uint8 contiguous bytes of the file (e.g. a read-only np.memmap)
    n_chunks : number of pieces (>= 0; 0 parses nothing)

    Returns
    -------
    status : 0 ok, 1 a feature left to trimesh, 2 a face index out of range, 4 a
        face index 0 (the first problem in file order, as a serial pass reports it)
    pos, col : (nv, 3) float32 (col valid when n_colour == nv)
    tex : (nt, 2) float32; nrm : (nn, 3) float32
    tri_v, tri_t, tri_n : (ntri, 3) int64 0-based indices (-1 = absent)
    n_colour : number of ``v`` lines with an RGB colour
    """
    n_chunks = int(n_chunks)
    if n_chunks < 0:
        raise ValueError("negative dimensions are not allowed")
    if n_chunks == 0 or len(buf) == 0:
        status, n_colour, raw = 0, 0, (b"",) * len(_ROWS)
    else:
        status, n_colour, raw = _native.obj_parse(buf, n_chunks=n_chunks)
    arrays = [np.frombuffer(b, dtype).reshape(-1, width) if len(b) else np.empty((0, width), dtype)
              for b, (dtype, width) in zip(raw, _ROWS)]
    pos, col, tex, nrm, tri_v, tri_t, tri_n = arrays
    return status, pos, col, tex, nrm, tri_v, tri_t, tri_n, n_colour


def index_vertices(fv, ft, fn, nv):
    """One vertex per distinct (v, vt, vn) index triple, numbered by first appearance.

    Parameters
    ----------
    fv, ft, fn : (c,) int64 position, UV and normal index of every face corner
        (ft/fn -1 when absent); nv : number of positions (every fv in [0, nv))

    Returns
    -------
    inverse : (c,) int32 vertex of each corner; first : (k,) int64 first corner of
    each vertex. Positions index a table directly, so this is one O(c) pass.
    """
    fv = np.ascontiguousarray(fv, dtype=np.int64)
    c = fv.shape[0]
    ft = np.ascontiguousarray(ft[:c], dtype=np.int64)
    fn = np.ascontiguousarray(fn[:c], dtype=np.int64)
    inverse = np.empty(c, np.int32)
    first = np.empty(c, np.int64)
    k = _native.obj_index_vertices(fv, ft, fn, n_positions=int(nv), inverse=inverse, first=first)
    return inverse, first[:k].copy()

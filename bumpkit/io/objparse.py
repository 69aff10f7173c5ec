"""Compiled kernels of the fast OBJ reader in :mod:`bumpkit.io.obj` (C, in ``bumpkit/csrc/objparse.c``).

The wrappers here size and allocate the numpy arrays; the C module parses the
bytes, one piece of the file per thread.
"""

import numpy as np

from .. import _native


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
    status : 0 ok, 1 a feature left to trimesh, 2 a face index out of range (the
        first problem in file order, as a serial pass reports it)
    pos, col : (nv, 3) float32 (col valid when n_colour == nv)
    tex : (nt, 2) float32; nrm : (nn, 3) float32
    tri_v, tri_t, tri_n : (ntri, 3) int64 0-based indices (-1 = absent)
    n_colour : number of ``v`` lines with an RGB colour
    """
    n_chunks = int(n_chunks)
    if n_chunks < 0:
        raise ValueError("negative dimensions are not allowed")
    if 0 < len(buf) < n_chunks:
        n_chunks = len(buf)  # a piece per byte at most: every piece has a first byte
    if n_chunks == 0 or len(buf) == 0:
        n_chunks = 0
        total = (0, 0, 0, 0)
    else:
        starts = np.empty(n_chunks + 1, np.int64)
        offsets = np.empty((n_chunks + 1, 4), np.int64)  # elements before each piece
        has_t, has_n = _native.obj_count(buf, n_chunks, starts, offsets)
        total = tuple(int(x) for x in offsets[n_chunks])
    nv, nt, nn, ntri = total
    pos = np.empty((nv, 3), np.float32)
    col = np.empty((nv, 3), np.float32)
    tex = np.empty((nt, 2), np.float32)
    nrm = np.empty((nn, 3), np.float32)
    tri_v = np.empty((ntri, 3), np.int64)
    tri_t = np.empty((ntri, 3), np.int64)
    tri_n = np.empty((ntri, 3), np.int64)
    if n_chunks == 0:
        return 0, pos, col, tex, nrm, tri_v, tri_t, tri_n, 0
    status, n_colour = _native.obj_parse(buf, n_chunks, starts, offsets, has_t, has_n,
                                       pos, col, tex, nrm, tri_v, tri_t, tri_n)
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
    ft = np.ascontiguousarray(ft, dtype=np.int64)
    fn = np.ascontiguousarray(fn, dtype=np.int64)
    c = fv.shape[0]
    if ft.shape[0] < c or fn.shape[0] < c:
        raise ValueError("ft and fn need one entry per corner")
    inverse = np.empty(c, np.int32)
    first = np.empty(c, np.int64)
    k = _native.obj_index_vertices(fv, ft, fn, int(nv), inverse, first, c)
    return inverse, first[:k].copy()

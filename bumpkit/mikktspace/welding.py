"""Stage 1: weld corners whose position, normal and UV are equal.

MikkTSpace runs on an unindexed corner list and first merges corners whose position,
normal and texture coordinate compare equal with float ``==``
(``GenerateSharedVerticesIndexList``). Only welded corners can share an edge, so the
weld decides the connectivity every later stage sees: corners that differ in any
attribute (a UV seam, a hard edge) never join a group.

Which corner of a welded class names the class matters too: the neighbour stage
sorts edges by these names, and the reference's edge sort leaves its last run
unsorted (see :mod:`.neighbors`), so the names decide which edges pair there. This
module therefore reproduces the reference's weld exactly: the corners are bucketed
into 2048 cells along the longest axis of their bounding box (``FindGridCell``),
each cell is split recursively at the middle of its own longest axis
(``MergeVertsFast``, an in-place partition), and in each leaf every corner takes
the name of the first equal corner before it in the leaf's order.
"""

from __future__ import annotations

import numba
import numpy as np

from ._f32 import ZERO
from ._sort import stable_sort

_CELLS = 2048
_HALF = np.float32(0.5)
_FCELLS = np.float32(_CELLS)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _grid_cell(fmin, fmax, fval):
    if fmax == fmin:            # 0 / 0 in the reference: NaN, which `as` maps to cell 0
        return 0
    x = _FCELLS * ((fval - fmin) / (fmax - fmin))
    if not (x >= ZERO):         # NaN (empty extent) and negatives: cell 0, as Rust's `as`
        return 0
    if x >= _FCELLS:
        return _CELLS - 1
    return int(x)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _same_vertex(P, N, UV, a, b):
    return a == b or (
        P[a, 0] == P[b, 0] and P[a, 1] == P[b, 1] and P[a, 2] == P[b, 2]
        and N[a, 0] == N[b, 0] and N[a, 1] == N[b, 1] and N[a, 2] == N[b, 2]
        and UV[a, 0] == UV[b, 0] and UV[a, 1] == UV[b, 1])


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _vertex_hash(bits, v):
    """FNV-1a style hash of a vertex's 8 float32 words (-0.0 hashed as +0.0)."""
    h = np.uint64(14695981039346656037)
    for arr in bits:
        for c in range(arr.shape[1]):
            x = arr[v, c]
            if x == np.uint32(0x80000000):
                x = np.uint32(0)
            h = (h ^ np.uint64(x)) * np.uint64(1099511628211)
    return np.int64(h)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _merge_leaf(P, N, UV, flat, bits, wid, ti, lo, hi):
    """Leaf of MergeVertsFast: each corner takes the name of the first equal corner
    before it in the leaf's order.

    The reference compares every corner with all before it, O(k^2); the result only
    depends on which corner of each class comes first, so a leaf whose corners are
    all equal (the usual case) is one pass, and a big mixed leaf (many corners at
    one position, e.g. a collapsed mesh) is sorted by hash instead.
    """
    first = flat[ti[lo]]
    uniform = True
    for l in range(lo + 1, hi + 1):
        if not _same_vertex(P, N, UV, first, flat[ti[l]]):
            uniform = False
            break
    if uniform:
        name = wid[ti[lo]]
        for l in range(lo + 1, hi + 1):
            wid[ti[l]] = name
        return
    k = hi - lo + 1
    if k <= 64:
        for l in range(lo, hi + 1):
            i = ti[l]
            for l2 in range(lo, l):
                i2 = ti[l2]
                if _same_vertex(P, N, UV, flat[wid[i]], flat[wid[i2]]):
                    wid[i] = wid[i2]
                    break
        return
    h = np.empty(k, np.int64)
    pos = np.empty(k, np.int64)
    dummy = np.empty(k, np.int64)
    for j in range(k):
        h[j] = _vertex_hash(bits, flat[ti[lo + j]])
        pos[j] = j
    stable_sort(h, pos, dummy, 0, k)      # by hash, then by leaf position
    heads = np.empty(k, np.int64)
    a = 0
    while a < k:
        b = a + 1
        while b < k and h[b] == h[a]:
            b += 1
        n_heads = 0
        for j in range(a, b):               # ascending leaf position within the run
            i = ti[lo + pos[j]]
            found = False
            for q in range(n_heads):
                if _same_vertex(P, N, UV, flat[i], flat[heads[q]]):
                    wid[i] = wid[heads[q]]
                    found = True
                    break
            if not found:
                heads[n_heads] = i
                n_heads += 1
        a = b


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _merge_cell(P, N, UV, flat, bits, wid, tx, ty, tz, ti, count, stack):
    """MergeVertsFast on one cell (coordinates tx, ty, tz and corner ids ti).

    The recursion is replaced by a stack; sub-ranges are independent, so the order
    they are processed in does not change the result.
    """
    stack[0, 0] = 0
    stack[0, 1] = count - 1
    sp = 1
    while sp > 0:
        sp -= 1
        lo = stack[sp, 0]
        hi = stack[sp, 1]
        x0 = tx[lo]
        x1 = x0
        y0 = ty[lo]
        y1 = y0
        z0 = tz[lo]
        z1 = z0
        for l in range(lo + 1, hi + 1):     # branch-free min/max, same extremes
            v = tx[l]
            x0 = v if v < x0 else x0
            x1 = v if v > x1 else x1
            v = ty[l]
            y0 = v if v < y0 else y0
            y1 = v if v > y1 else y1
            v = tz[l]
            z0 = v if v < z0 else z0
            z1 = v if v > z1 else z1
        dx = x1 - x0
        dy = y1 - y0
        dz = z1 - z0
        if dy > dx and dy > dz:
            ch = ty
            cmin = y0
            cmax = y1
        elif dz > dx:
            ch = tz
            cmin = z0
            cmax = z1
        else:
            ch = tx
            cmin = x0
            cmax = x1
        sep = _HALF * (cmax + cmin)
        if sep >= cmax or sep <= cmin:
            _merge_leaf(P, N, UV, flat, bits, wid, ti, lo, hi)
            continue
        iL = lo
        iR = hi
        while iL < iR:
            ready_l = False
            ready_r = False
            while not ready_l and iL < iR:
                ready_l = not (ch[iL] < sep)
                if not ready_l:
                    iL += 1
            while not ready_r and iL < iR:
                ready_r = ch[iR] < sep
                if not ready_r:
                    iR -= 1
            if ready_l and ready_r:
                t = tx[iL]
                tx[iL] = tx[iR]
                tx[iR] = t
                t = ty[iL]
                ty[iL] = ty[iR]
                ty[iR] = t
                t = tz[iL]
                tz[iL] = tz[iR]
                tz[iR] = t
                j = ti[iL]
                ti[iL] = ti[iR]
                ti[iR] = j
                iL += 1
                iR -= 1
        if iL == iR:
            if ch[iR] < sep:
                iL += 1
            else:
                iR -= 1
        if lo < iR:
            stack[sp, 0] = lo
            stack[sp, 1] = iR
            sp += 1
        if iL < hi:
            stack[sp, 0] = iL
            stack[sp, 1] = hi
            sp += 1


@numba.njit(cache=True, nogil=True, error_model="numpy", parallel=True)
def reference_weld(P, N, UV, flat, bits):
    """Welded name of every corner, exactly as the reference computes it.

    Parameters
    ----------
    P, N : (n, 3) float32 vertex positions and normals; UV : (n, 2) float32
    flat : (c,) int64 vertex of each corner (c = 3 m, corner 3 f + k)
    bits : (P, N, UV) viewed as uint32, to hash vertices when merging very large
        leaves in O(k log k)

    Returns
    -------
    wid : (c,) int64, the corner that names each corner's class (wid[wid] == wid)

    Cells are independent, so they are merged in parallel.
    """
    nc = flat.shape[0]
    wid = np.arange(nc)
    if nc < 2:
        return wid
    # bounding box, cells and the per-cell corner table, over chunks of corners
    n_chunks = 16
    cmin = np.empty((n_chunks, 3), np.float32)
    cmax = np.empty((n_chunks, 3), np.float32)
    for c in numba.prange(n_chunks):
        i0 = nc * c // n_chunks
        i1 = nc * (c + 1) // n_chunks
        p = flat[max(i0, 0) if i0 < nc else 0]
        for d in range(3):
            cmin[c, d] = P[p, d]
            cmax[c, d] = P[p, d]
        for i in range(i0, i1):
            p = flat[i]
            for d in range(3):
                v = P[p, d]
                cmin[c, d] = v if v < cmin[c, d] else cmin[c, d]
                cmax[c, d] = v if v > cmax[c, d] else cmax[c, d]
    vmin = cmin[0].copy()
    vmax = cmax[0].copy()
    for c in range(1, n_chunks):
        for d in range(3):
            vmin[d] = min(vmin[d], cmin[c, d])
            vmax[d] = max(vmax[d], cmax[c, d])
    dim = vmax - vmin
    ch = 0
    if dim[1] > dim[0] and dim[1] > dim[2]:
        ch = 1
    elif dim[2] > dim[0]:
        ch = 2
    fmin = vmin[ch]
    fmax = vmax[ch]
    cell = np.empty(nc, np.int32)
    counts = np.zeros((n_chunks, _CELLS), np.int64)
    for c in numba.prange(n_chunks):
        for i in range(nc * c // n_chunks, nc * (c + 1) // n_chunks):
            k = _grid_cell(fmin, fmax, P[flat[i], ch])
            cell[i] = k
            counts[c, k] += 1
    start = np.zeros(_CELLS + 1, np.int64)
    offset = np.empty((n_chunks, _CELLS), np.int64)
    for k in range(_CELLS):
        s = start[k]
        for c in range(n_chunks):              # chunk order keeps corner order per cell
            offset[c, k] = s
            s += counts[c, k]
        start[k + 1] = s
    table = np.empty(nc, np.int64)
    for c in numba.prange(n_chunks):
        fill = offset[c].copy()
        for i in range(nc * c // n_chunks, nc * (c + 1) // n_chunks):
            k = cell[i]
            table[fill[k]] = i
            fill[k] += 1
    for k in numba.prange(_CELLS):
        count = start[k + 1] - start[k]
        if count < 2:
            continue
        tx = np.empty(count, np.float32)
        ty = np.empty(count, np.float32)
        tz = np.empty(count, np.float32)
        ti = np.empty(count, np.int64)
        stack = np.empty((count + 2, 2), np.int64)
        for e in range(count):
            i = table[start[k] + e]
            p = flat[i]
            tx[e] = P[p, 0]
            ty[e] = P[p, 1]
            tz[e] = P[p, 2]
            ti[e] = i
        _merge_cell(P, N, UV, flat, bits, wid, tx, ty, tz, ti, count, stack)
    return wid


def weld_corners(positions, normals, uvs, triangles):
    """Welded names per corner.

    Returns
    -------
    wc : (m, 3) int64, the naming corner (3 f + k) of each corner's class
    wv : (m, 3) int64, the vertex of that naming corner: equal ids <=> welded, and
        usable to look up the class's position, normal and UV
    """
    flat = np.ascontiguousarray(triangles.reshape(-1), dtype=np.int64)
    # float bits (free views) for hashing the rare large mixed leaves
    bits = (positions.view(np.uint32), normals.view(np.uint32), uvs.view(np.uint32))
    wid = reference_weld(positions, normals, uvs, flat, bits)
    wc = wid.reshape(-1, 3)
    return wc, flat[wc]

"""Compiled (numba) kernels of the fast OBJ reader in :mod:`bumpkit.objio`.

Kept in their own module, defined at top level, so numba's on-disk cache works
(it does not cache closures) and ``bumpkit.objio`` stays importable without numba.
"""

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def parse_float(buf, i, n):
    # returns (value, next index, ok)
    while i < n and (buf[i] == 32 or buf[i] == 9):
        i += 1
    neg = False
    if i < n and (buf[i] == 45 or buf[i] == 43):
        neg = buf[i] == 45
        i += 1
    if i < n and (buf[i] | 32) in (110, 105):  # nan / inf: let validation report them
        j = i
        while j < n and buf[j] > 32:
            j += 1
        word = (buf[i] | 32)
        val = np.nan if word == 110 else np.inf
        return (-val if neg else val), j, True
    mant = 0
    ndig = 0
    exp10 = 0
    seen = False
    while i < n and 48 <= buf[i] <= 57:
        seen = True
        if ndig < 18:
            mant = mant * 10 + (buf[i] - 48)
            ndig += 1 if (mant > 0) else 0
        else:
            exp10 += 1
        i += 1
    if i < n and buf[i] == 46:
        i += 1
        while i < n and 48 <= buf[i] <= 57:
            seen = True
            if ndig < 18:
                mant = mant * 10 + (buf[i] - 48)
                ndig += 1 if (mant > 0) else 0
                exp10 -= 1
            i += 1
    if not seen:
        return 0.0, i, False
    if i < n and (buf[i] | 32) == 101:
        i += 1
        eneg = False
        if i < n and (buf[i] == 45 or buf[i] == 43):
            eneg = buf[i] == 45
            i += 1
        e = 0
        eseen = False
        while i < n and 48 <= buf[i] <= 57:
            e = e * 10 + (buf[i] - 48)
            eseen = True
            i += 1
        if not eseen:
            return 0.0, i, False
        exp10 += -e if eneg else e
    val = float(mant)
    # exact powers of ten up to 1e22 keep this correctly rounded for <= 15 digits
    if exp10 < 0:
        if exp10 >= -22:
            val = val / 10.0 ** (-exp10)
        else:
            val = val * 10.0 ** exp10
    elif exp10 > 0:
        val = val * 10.0 ** exp10
    return (-val if neg else val), i, True

@numba.njit(cache=True, nogil=True)
def parse_int(buf, i, n):
    neg = False
    if i < n and buf[i] == 45:
        neg = True
        i += 1
    v = 0
    seen = False
    while i < n and 48 <= buf[i] <= 57:
        v = v * 10 + (buf[i] - 48)
        seen = True
        i += 1
    return (-v if neg else v), i, seen

@numba.njit(cache=True, nogil=True)
def _parse_range(buf, i, n, iv, it, inn, itri, lim_v, lim_t, lim_n, lim_tri, has_t, has_n,
                 pos, col, tex, nrm, tri_v, tri_t, tri_n):
    """Parse the lines in buf[i:n] into the arrays from row (iv, it, inn, itri) on.

    Face indices become 0-based (-1 = absent); relative indices and the range check
    use the element counts so far, so a chunk started with the counts of the chunks
    before it reads exactly as a serial pass would. ``has_t``/``has_n``: the face
    format of the file's first face (-1: take it from the first face seen).

    Returns (status, n_v, n_vt, n_vn, n_triangles, n_colour_lines) with the counts
    where the range stopped; status 0 ok, 1 a feature left to trimesh, 2 an index
    out of range, 3 more elements than the ``lim_*`` rows reserved for the range.
    """
    ncol = 0
    cv = np.empty(64, np.int64)
    ct = np.empty(64, np.int64)
    cn = np.empty(64, np.int64)
    while i < n:
        while i < n and (buf[i] == 32 or buf[i] == 9):
            i += 1
        if i >= n:
            break
        c = buf[i]
        c1 = buf[i + 1] if i + 1 < n else 10
        if c == 118 and (c1 == 32 or c1 == 9):
            if iv >= lim_v:
                return 3, iv, it, inn, itri, ncol
            i += 1
            for k in range(3):
                val, i, ok = parse_float(buf, i, n)
                if not ok:
                    return 1, iv, it, inn, itri, ncol
                pos[iv, k] = val
            # optional r g b
            j = i
            while j < n and (buf[j] == 32 or buf[j] == 9):
                j += 1
            if j < n and buf[j] != 10 and buf[j] != 13 and buf[j] != 35:
                for k in range(3):
                    val, i, ok = parse_float(buf, i, n)
                    if not ok:
                        return 1, iv, it, inn, itri, ncol
                    col[iv, k] = val
                ncol += 1
            iv += 1
        elif c == 118 and c1 == 116:
            if it >= lim_t:
                return 3, iv, it, inn, itri, ncol
            i += 2
            for k in range(2):
                val, i, ok = parse_float(buf, i, n)
                if not ok:
                    return 1, iv, it, inn, itri, ncol
                tex[it, k] = val
            it += 1
        elif c == 118 and c1 == 110:
            if inn >= lim_n:
                return 3, iv, it, inn, itri, ncol
            i += 2
            for k in range(3):
                val, i, ok = parse_float(buf, i, n)
                if not ok:
                    return 1, iv, it, inn, itri, ncol
                nrm[inn, k] = val
            inn += 1
        elif c == 102 and (c1 == 32 or c1 == 9):
            i += 1
            k = 0
            while True:
                while i < n and (buf[i] == 32 or buf[i] == 9):
                    i += 1
                if i >= n or buf[i] == 10 or buf[i] == 13 or buf[i] == 35:
                    break
                if k >= 64:
                    return 1, iv, it, inn, itri, ncol
                a, i, ok = parse_int(buf, i, n)
                if not ok:
                    return 1, iv, it, inn, itri, ncol
                b = 0
                cc = 0
                ft = 0
                fn = 0
                if i < n and buf[i] == 47:
                    i += 1
                    if i < n and buf[i] != 47:
                        b, i, ok = parse_int(buf, i, n)
                        if not ok:
                            return 1, iv, it, inn, itri, ncol
                        ft = 1
                    if i < n and buf[i] == 47:
                        i += 1
                        cc, i, ok = parse_int(buf, i, n)
                        if not ok:
                            return 1, iv, it, inn, itri, ncol
                        fn = 1
                if i < n and buf[i] > 32:
                    return 1, iv, it, inn, itri, ncol
                if has_t < 0:
                    has_t = ft
                    has_n = fn
                elif ft != has_t or fn != has_n:
                    return 1, iv, it, inn, itri, ncol  # mixed face formats
                # 1-based, negative = relative to the elements read so far
                a = a - 1 if a > 0 else iv + a
                b = (b - 1 if b > 0 else it + b) if ft else -1
                cc = (cc - 1 if cc > 0 else inn + cc) if fn else -1
                if a < 0 or a >= iv or (ft and (b < 0 or b >= it)) or (fn and (cc < 0 or cc >= inn)):
                    return 2, iv, it, inn, itri, ncol
                cv[k] = a
                ct[k] = b
                cn[k] = cc
                k += 1
            if k < 3:
                return 1, iv, it, inn, itri, ncol
            if itri + k - 2 > lim_tri:
                return 3, iv, it, inn, itri, ncol
            for m in range(1, k - 1):  # fan, as trimesh triangulates
                tri_v[itri, 0] = cv[0]
                tri_v[itri, 1] = cv[m]
                tri_v[itri, 2] = cv[m + 1]
                tri_t[itri, 0] = ct[0]
                tri_t[itri, 1] = ct[m]
                tri_t[itri, 2] = ct[m + 1]
                tri_n[itri, 0] = cn[0]
                tri_n[itri, 1] = cn[m]
                tri_n[itri, 2] = cn[m + 1]
                itri += 1
        elif not (c == 35 or c == 10 or c == 13 or c == 111 or c == 103 or c == 115):
            return 1, iv, it, inn, itri, ncol  # mtllib/usemtl/l/p/curves...: trimesh's job
        while i < n and buf[i] != 10:
            i += 1
        i += 1
    return 0, iv, it, inn, itri, ncol



@numba.njit(cache=True, nogil=True)
def _face_format(buf, i, n):
    """(has uv index, has normal index) of the face corner token starting at buf[i]."""
    _, i, _ = parse_int(buf, i, n)
    ft = 0
    fn = 0
    if i < n and buf[i] == 47:
        i += 1
        if i < n and buf[i] != 47:
            ft = 1
            _, i, _ = parse_int(buf, i, n)
        if i < n and buf[i] == 47:
            fn = 1
    return ft, fn


@numba.njit(cache=True, nogil=True)
def _count_range(buf, i, n):
    """Counts of v, vt, vn lines and triangles in buf[i:n], and the first face's
    format (2 has_t + has_n, -1 without faces), counted the way _parse_range reads."""
    nv = nt = nn = ntri = 0
    fmt = -1
    while i < n:
        while i < n and (buf[i] == 32 or buf[i] == 9):
            i += 1
        if i >= n:
            break
        c = buf[i]
        c1 = buf[i + 1] if i + 1 < n else 10
        if c == 118 and (c1 == 32 or c1 == 9):
            nv += 1
        elif c == 118 and c1 == 116:
            nt += 1
        elif c == 118 and c1 == 110:
            nn += 1
        elif c == 102 and (c1 == 32 or c1 == 9):
            i += 1
            k = 0
            while True:  # corner tokens up to the end of the line or a comment
                while i < n and (buf[i] == 32 or buf[i] == 9):
                    i += 1
                if i >= n or buf[i] == 10 or buf[i] == 13 or buf[i] == 35:
                    break
                if fmt < 0:
                    ft, fn = _face_format(buf, i, n)
                    fmt = 2 * ft + fn
                k += 1
                while i < n and buf[i] > 32 and buf[i] != 35:
                    i += 1
            ntri += max(k - 2, 0)
        while i < n and buf[i] != 10:
            i += 1
        i += 1
    return nv, nt, nn, ntri, fmt


@numba.njit(cache=True, nogil=True, parallel=True)
def parse_obj(buf, n_chunks):
    """Parse a whole OBJ in ``n_chunks`` pieces on all cores.

    A counting pass over the pieces (in parallel) sizes the arrays exactly and
    gives each piece the element counts before it; then the pieces are parsed in
    parallel into their own rows. The result equals one serial pass.

    Returns
    -------
    status : 0 ok, 1 a feature left to trimesh, 2 a face index out of range (the
        first problem in file order, as a serial pass reports it)
    pos, col : (nv, 3) float32 (col valid when n_colour == nv)
    tex : (nt, 2) float32; nrm : (nn, 3) float32
    tri_v, tri_t, tri_n : (ntri, 3) int64 0-based indices (-1 = absent)
    n_colour : number of ``v`` lines with an RGB colour
    """
    n = buf.shape[0]
    starts = np.empty(n_chunks + 1, np.int64)
    starts[0] = 0
    starts[n_chunks] = n
    for c in range(1, n_chunks):  # piece boundaries just after a newline
        p = max(n * c // n_chunks, starts[c - 1], 1)
        while p < n and buf[p - 1] != 10:
            p += 1
        starts[c] = p
    counts = np.zeros((n_chunks + 1, 5), np.int64)
    for c in numba.prange(n_chunks):
        nv, nt, nn, ntri, fmt = _count_range(buf, starts[c], starts[c + 1])
        counts[c + 1, 0] = nv
        counts[c + 1, 1] = nt
        counts[c + 1, 2] = nn
        counts[c + 1, 3] = ntri
        counts[c + 1, 4] = fmt
    has_t = -1
    has_n = -1
    for c in range(1, n_chunks + 1):
        if counts[c, 4] >= 0:
            has_t = counts[c, 4] // 2
            has_n = counts[c, 4] % 2
            break
    offsets = np.zeros((n_chunks + 1, 4), np.int64)  # elements before each piece
    for c in range(n_chunks):
        for j in range(4):
            offsets[c + 1, j] = offsets[c, j] + counts[c + 1, j]
    pos = np.empty((offsets[n_chunks, 0], 3), np.float32)
    col = np.empty((offsets[n_chunks, 0], 3), np.float32)
    tex = np.empty((offsets[n_chunks, 1], 2), np.float32)
    nrm = np.empty((offsets[n_chunks, 2], 3), np.float32)
    tri_v = np.empty((offsets[n_chunks, 3], 3), np.int64)
    tri_t = np.empty((offsets[n_chunks, 3], 3), np.int64)
    tri_n = np.empty((offsets[n_chunks, 3], 3), np.int64)
    result = np.zeros((n_chunks, 6), np.int64)
    for c in numba.prange(n_chunks):
        o = offsets[c]
        e = offsets[c + 1]
        status, iv, it, inn, itri, ncol = _parse_range(
            buf, starts[c], starts[c + 1], o[0], o[1], o[2], o[3], e[0], e[1], e[2], e[3],
            has_t, has_n, pos, col, tex, nrm, tri_v, tri_t, tri_n)
        if status == 0 and (iv != e[0] or it != e[1] or inn != e[2] or itri != e[3]):
            status = 1  # the two passes disagree: leave the file to trimesh
        result[c, 0] = status
        result[c, 1] = ncol
    status = 0
    n_colour = 0
    for c in range(n_chunks):
        n_colour += result[c, 1]
        if status == 0:
            status = 1 if result[c, 0] == 3 else result[c, 0]  # 3: passes disagree
    return status, pos, col, tex, nrm, tri_v, tri_t, tri_n, n_colour


@numba.njit(cache=True, nogil=True)
def index_vertices(fv, ft, fn, nv):
    """One vertex per distinct (v, vt, vn) index triple, numbered by first appearance.

    Parameters
    ----------
    fv, ft, fn : (c,) int64 position, UV and normal index of every face corner
        (ft/fn -1 when absent); nv : number of positions

    Returns
    -------
    inverse : (c,) int32 vertex of each corner; first : (k,) int64 first corner of
    each vertex. Positions index a table directly, so this is one O(c) pass.
    """
    c = fv.shape[0]
    head = np.full(nv, -1, np.int64)     # first vertex using each position
    nxt = np.empty(c, np.int64)          # next vertex with the same position
    vt = np.empty(c, np.int64)
    vn = np.empty(c, np.int64)
    first = np.empty(c, np.int64)
    inverse = np.empty(c, np.int32)
    k = 0
    for r in range(c):
        v = fv[r]
        t = ft[r]
        q = fn[r]
        e = head[v]
        last = -1
        while e >= 0 and not (vt[e] == t and vn[e] == q):
            last = e
            e = nxt[e]
        if e < 0:
            e = k
            k += 1
            vt[e] = t
            vn[e] = q
            nxt[e] = -1
            first[e] = r
            if last < 0:
                head[v] = e
            else:
                nxt[last] = e
        inverse[r] = e
    return inverse, first[:k].copy()

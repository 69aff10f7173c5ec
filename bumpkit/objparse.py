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
def count(buf):
    """Counts of v, vt, vn lines, face corners, triangles; status."""
    n = buf.shape[0]
    nv = nt = nn = ncorner = ntri = 0
    status = 0
    i = 0
    while i < n:
        # at line start: skip blanks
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
            # count corner tokens
            j = i + 1
            k = 0
            while j < n and buf[j] != 10 and buf[j] != 13:
                if buf[j] > 32 and (buf[j - 1] == 32 or buf[j - 1] == 9):
                    k += 1
                j += 1
            if k < 3:
                status = 1
            ncorner += k
            ntri += max(k - 2, 0)
        elif c == 35 or c == 10 or c == 13 or c == 111 or c == 103 or c == 115:
            pass  # comment, blank, o, g, s
        else:
            status = 1  # mtllib/usemtl/l/p/curves...: trimesh's job
        while i < n and buf[i] != 10:
            i += 1
        i += 1
    return nv, nt, nn, ncorner, ntri, status

@numba.njit(cache=True, nogil=True)
def parse(buf, pos, col, tex, nrm, tri_v, tri_t, tri_n):
    """Fill arrays in one pass; face indices become 0-based (-1 = absent).

    Returns (status, n_v, n_vt, n_vn, n_triangles, n_colour_lines); status 0 ok,
    1 a feature left to trimesh, 2 an index out of range, 3 an array too small
    (call again with the exact sizes from :func:`count`).
    """
    n = buf.shape[0]
    iv = it = inn = itri = 0
    ncol = 0
    has_t = -1  # face format, fixed by the first face
    has_n = -1
    cv = np.empty(64, np.int64)
    ct = np.empty(64, np.int64)
    cn = np.empty(64, np.int64)
    i = 0
    while i < n:
        while i < n and (buf[i] == 32 or buf[i] == 9):
            i += 1
        if i >= n:
            break
        c = buf[i]
        c1 = buf[i + 1] if i + 1 < n else 10
        if c == 118 and (c1 == 32 or c1 == 9):
            if iv >= pos.shape[0]:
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
            if it >= tex.shape[0]:
                return 3, iv, it, inn, itri, ncol
            i += 2
            for k in range(2):
                val, i, ok = parse_float(buf, i, n)
                if not ok:
                    return 1, iv, it, inn, itri, ncol
                tex[it, k] = val
            it += 1
        elif c == 118 and c1 == 110:
            if inn >= nrm.shape[0]:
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
            if itri + k - 2 > tri_v.shape[0]:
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
def count_lines(buf):
    n = 0
    for i in range(buf.shape[0]):
        if buf[i] == 10:
            n += 1
    return n + 1

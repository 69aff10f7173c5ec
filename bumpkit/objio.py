"""Fast Wavefront OBJ reading for the common v/vt/vn/f case, and OBJ writing.

trimesh's OBJ loader spends most of its time in Python string handling (about
9 s for a 1M-triangle file here); this reader parses the bytes in one compiled
pass (numba) and is ~20x faster. It handles ``v`` (optionally with RGB
colours), ``vt``, ``vn``, ``f`` with any of the ``a``, ``a/b``, ``a//c``,
``a/b/c`` forms, negative (relative) indices, n-gons (fan-triangulated) and
ignores ``o``, ``g``, ``s`` and comments, exactly as trimesh does by default.
Files with materials (``mtllib``/``usemtl``), free-form geometry, lines or
mixed face formats are left to trimesh (:func:`read_obj_fast` returns None).

Vertices are the distinct (position, uv, normal) index triples the faces use,
so UV seams and normal creases survive, as with trimesh's ``process=False``.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from .errors import InputError

#: Files smaller than this go to trimesh: it is fast enough there and the
#: compiled reader's first call costs a numba import.
FAST_OBJ_MIN_BYTES = 4 << 20

_OK, _FALLBACK, _BAD_INDEX = 0, 1, 2

_kernels = None


def _build_kernels():
    import numba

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
        """Fill arrays; face indices become 0-based (-1 = absent). Returns (status, ncolor_lines)."""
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
                i += 1
                for k in range(3):
                    val, i, ok = parse_float(buf, i, n)
                    if not ok:
                        return 1, ncol
                    pos[iv, k] = val
                # optional r g b
                j = i
                while j < n and (buf[j] == 32 or buf[j] == 9):
                    j += 1
                if j < n and buf[j] != 10 and buf[j] != 13 and buf[j] != 35:
                    for k in range(3):
                        val, i, ok = parse_float(buf, i, n)
                        if not ok:
                            return 1, ncol
                        col[iv, k] = val
                    ncol += 1
                iv += 1
            elif c == 118 and c1 == 116:
                i += 2
                for k in range(2):
                    val, i, ok = parse_float(buf, i, n)
                    if not ok:
                        return 1, ncol
                    tex[it, k] = val
                it += 1
            elif c == 118 and c1 == 110:
                i += 2
                for k in range(3):
                    val, i, ok = parse_float(buf, i, n)
                    if not ok:
                        return 1, ncol
                    nrm[inn, k] = val
                inn += 1
            elif c == 102:
                i += 1
                k = 0
                while True:
                    while i < n and (buf[i] == 32 or buf[i] == 9):
                        i += 1
                    if i >= n or buf[i] == 10 or buf[i] == 13 or buf[i] == 35:
                        break
                    if k >= 64:
                        return 1, ncol
                    a, i, ok = parse_int(buf, i, n)
                    if not ok:
                        return 1, ncol
                    b = 0
                    cc = 0
                    ft = 0
                    fn = 0
                    if i < n and buf[i] == 47:
                        i += 1
                        if i < n and buf[i] != 47:
                            b, i, ok = parse_int(buf, i, n)
                            if not ok:
                                return 1, ncol
                            ft = 1
                        if i < n and buf[i] == 47:
                            i += 1
                            cc, i, ok = parse_int(buf, i, n)
                            if not ok:
                                return 1, ncol
                            fn = 1
                    if i < n and buf[i] > 32:
                        return 1, ncol
                    if has_t < 0:
                        has_t = ft
                        has_n = fn
                    elif ft != has_t or fn != has_n:
                        return 1, ncol  # mixed face formats
                    # 1-based, negative = relative to the elements read so far
                    a = a - 1 if a > 0 else iv + a
                    b = (b - 1 if b > 0 else it + b) if ft else -1
                    cc = (cc - 1 if cc > 0 else inn + cc) if fn else -1
                    if a < 0 or a >= iv or (ft and (b < 0 or b >= it)) or (fn and (cc < 0 or cc >= inn)):
                        return 2, ncol
                    cv[k] = a
                    ct[k] = b
                    cn[k] = cc
                    k += 1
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
            while i < n and buf[i] != 10:
                i += 1
            i += 1
        return 0, ncol

    return count, parse


def read_obj_fast(path: str | Path, *, force: bool = False):
    """Parse an OBJ with the compiled reader; None when trimesh should read it.

    Parameters
    ----------
    path : OBJ file.
    force : use the compiled reader even for small files.

    Returns
    -------
    MeshFile or None
    """
    from .meshio import MeshFile, Primitive

    global _kernels
    path = Path(path)
    if not force and path.stat().st_size < FAST_OBJ_MIN_BYTES:
        return None
    if _kernels is None:
        _kernels = _build_kernels()
    count, parse = _kernels
    buf = np.fromfile(path, dtype=np.uint8)
    nv, nt, nn, ncorner, ntri, status = count(buf)
    if status != _OK or ntri == 0:
        return None  # trimesh reports empty files / point clouds / other features
    pos = np.empty((nv, 3), np.float64)
    col = np.empty((nv, 3), np.float64)
    tex = np.empty((nt, 2), np.float64)
    nrm = np.empty((nn, 3), np.float64)
    tri_v = np.empty((ntri, 3), np.int64)
    tri_t = np.empty((ntri, 3), np.int64)
    tri_n = np.empty((ntri, 3), np.int64)
    status, ncol = parse(buf, pos, col, tex, nrm, tri_v, tri_t, tri_n)
    del buf
    if status == _BAD_INDEX:
        raise InputError(f"{path}: face indices out of range ({nv} positions, {nt} UVs, {nn} normals)")
    if status != _OK or ncol not in (0, nv):
        return None
    has_t = bool(tri_t[0, 0] >= 0)
    has_n = bool(tri_n[0, 0] >= 0)
    if nv * max(nt, 1) * max(nn, 1) >= 2 ** 62:
        return None
    # one output vertex per distinct (v, vt, vn) triple the faces use
    key = tri_v.ravel()
    if has_t:
        key = key * nt + tri_t.ravel()
    if has_n:
        key = key * nn + tri_n.ravel()
    uniq, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    triangles = inverse.reshape(-1, 3).astype(np.int32)
    vi = tri_v.ravel()[first]
    prim = Primitive(positions=pos[vi].astype(np.float32), triangles=triangles, name=path.stem)
    if has_t:
        prim.uvs = tex[tri_t.ravel()[first]].astype(np.float32)
    if has_n:
        prim.normals = nrm[tri_n.ravel()[first]].astype(np.float32)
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
    from .outputs import atomic_output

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

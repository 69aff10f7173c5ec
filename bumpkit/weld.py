"""Weld per-corner (or per-vertex) attributes into indexed vertices.

``weld(keys...)`` finds the rows that are equal in *every* key array and gives each
distinct combination one output vertex, so a vertex is split only where some
attribute differs. It is the inverse of "unwelding" an indexed mesh into a corner
list, the step glTF-Transform calls ``weld()`` after ``tangents()``.

Equality is exact: float keys compare by value (``-0.0`` equals ``0.0``; all NaNs are
equal to each other), integer keys by value. No tolerance is applied, on purpose:
welding with a tolerance would merge corners that MikkTSpace kept apart and
change the tangent frame.
"""

from __future__ import annotations

import numba
import numpy as np


def _as_words(key: np.ndarray, m: int, name: str) -> np.ndarray:
    """(m, w) uint32 view of one key array, floats canonicalised (-0 -> +0, one NaN)."""
    a = np.asarray(key)
    if a.ndim == 0 or a.shape[0] != m:
        raise ValueError(f"weld: key {name} has {a.shape[0] if a.ndim else 0} rows, "
                         f"expected {m}")
    a = a.reshape(m, -1)
    if a.dtype.kind == "f":
        a = a.astype(np.float64 if a.dtype.itemsize > 4 else np.float32, copy=True)
        a += 0.0                        # -0.0 + 0.0 == +0.0: value semantics for zero
        a[np.isnan(a)] = np.nan         # one NaN bit pattern
    elif a.dtype.kind == "b":
        a = a.astype(np.uint8)
    elif a.dtype.kind not in "iu":
        raise ValueError(f"weld: key {name} has unsupported dtype {a.dtype}")
    a = np.ascontiguousarray(a)
    nbytes = a.shape[1] * a.dtype.itemsize
    pad = (-nbytes) % 4
    raw = a.view(np.uint8).reshape(m, nbytes)
    if pad:
        raw = np.concatenate([raw, np.zeros((m, pad), np.uint8)], axis=1)
    return np.ascontiguousarray(raw).view(np.uint32).reshape(m, -1)


def weld(*keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Give every distinct combination of key rows one index.

    Parameters
    ----------
    *keys : arrays with the same first dimension m
        Any shape (m, ...) and any numeric or bool dtype, e.g. the input vertex
        index (m,) int and the tangent (m, 4) float32 of each corner.

    Returns
    -------
    index : (m,) int64
        Output vertex of each row. Vertices are numbered in order of first
        appearance, so ``index[representative] == arange(k)``.
    representative : (k,) int64
        The first row of each output vertex (ascending): gather any per-row
        attribute with it, ``attr[representative]``.

    Examples
    --------
    >>> import numpy as np
    >>> weld(np.array([3, 3, 5, 3]), np.array([[0., 1.], [0., 1.], [0., 1.], [-0., 2.]]))
    (array([0, 0, 1, 2]), array([0, 2, 3]))
    """
    if not keys:
        raise ValueError("weld: needs at least one key array")
    m = np.asarray(keys[0]).shape[0] if np.asarray(keys[0]).ndim else 0
    words = np.concatenate([_as_words(k, m, str(i)) for i, k in enumerate(keys)], axis=1)
    if m == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    index, representative = first_occurrence_ids(np.ascontiguousarray(words))
    return index, representative


@numba.njit(cache=True, nogil=True, error_model="numpy")
def first_occurrence_ids(words):
    """Hash-weld rows of a (m, w) uint32 array: O(m) with open addressing.

    Returns (index (m,) int64 numbered by first appearance, representative (k,) int64).
    """
    m, w = words.shape
    size = 1
    while size < 2 * m:
        size *= 2
    mask = np.uint64(size - 1)
    table = np.full(size, -1, np.int64)        # row index of the slot's first occurrence
    index = np.empty(m, np.int64)
    rep = np.empty(m, np.int64)
    k = 0
    for r in range(m):
        h = np.uint64(14695981039346656037)
        for c in range(w):
            h = (h ^ np.uint64(words[r, c])) * np.uint64(1099511628211)
        h ^= h >> np.uint64(29)
        slot = h & mask
        while True:
            s = table[slot]
            if s < 0:
                table[slot] = r
                index[r] = k
                rep[k] = r
                k += 1
                break
            same = True
            for c in range(w):
                if words[s, c] != words[r, c]:
                    same = False
                    break
            if same:
                index[r] = index[s]
                break
            slot = (slot + np.uint64(1)) & mask
    return index, rep[:k].copy()


def weld_by_vertex(vertex: np.ndarray, values: np.ndarray, n_vertices: int
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Split indexed vertices only where their corners carry different values.

    The fast path of ``weld(vertex, values)`` for the common case "corners of an
    indexed mesh plus one new per-corner attribute" (tangents after MikkTSpace):
    output vertex v < n_vertices is input vertex v with the value of its first
    corner; corners of v with another value get extra vertices numbered from
    n_vertices on, in order of first appearance. Nothing splits -> k == n_vertices
    and the output index equals the input one. Values compare with float ``==``.

    Parameters
    ----------
    vertex : (m,) int, input vertex of each corner (< n_vertices)
    values : (m, w) float32 or float64
    n_vertices : int

    Returns
    -------
    index : (m,) int64, output vertex of each corner
    source : (k,) int64, input vertex of each output vertex (arange(n) first)
    corner : (k,) int64, a corner carrying each output vertex's value, -1 for input
        vertices no corner references: ``values[corner]`` gives the per-vertex values
    """
    vertex = np.ascontiguousarray(vertex, dtype=np.int64).reshape(-1)
    values = np.ascontiguousarray(values)
    values = values.reshape(len(vertex), -1)
    return _weld_by_vertex(vertex, values, int(n_vertices))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _weld_by_vertex(vertex, values, n):
    m, w = values.shape
    first = np.full(n, -1, np.int64)          # first corner of each input vertex
    head = np.full(n, -1, np.int64)           # first extra output vertex of each input
    nxt = np.empty(m, np.int64)               # next extra output vertex of the same input
    extra_corner = np.empty(m, np.int64)      # a corner carrying each extra vertex's value
    index = np.empty(m, np.int64)
    n_extra = 0
    for c in range(m):
        v = vertex[c]
        f = first[v]
        if f < 0:
            first[v] = c
            index[c] = v
            continue
        same = True
        for j in range(w):
            if values[c, j] != values[f, j]:
                same = False
                break
        if same:
            index[c] = v
            continue
        e = head[v]
        last = -1
        found = -1
        while e >= 0:
            r = extra_corner[e]
            same = True
            for j in range(w):
                if values[c, j] != values[r, j]:
                    same = False
                    break
            if same:
                found = e
                break
            last = e
            e = nxt[e]
        if found < 0:
            found = n_extra
            n_extra += 1
            extra_corner[found] = c
            nxt[found] = -1
            if last < 0:
                head[v] = found
            else:
                nxt[last] = found
        index[c] = n + found
    source = np.empty(n + n_extra, np.int64)
    corner = np.empty(n + n_extra, np.int64)
    for v in range(n):
        source[v] = v
        corner[v] = first[v]
    for e in range(n_extra):
        source[n + e] = vertex[extra_corner[e]]
        corner[n + e] = extra_corner[e]
    return index, source, corner

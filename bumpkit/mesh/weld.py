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

import numpy as np

from .. import _native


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


def first_occurrence_ids(words):
    """Hash-weld rows of a (m, w) uint32 array: O(m) with open addressing.

    Returns (index (m,) int64 numbered by first appearance, representative (k,) int64).
    Integer arrays of at most 4 bytes per element are accepted too (widened to uint32,
    which keeps equality).
    """
    words = np.asarray(words)
    if words.ndim != 2:
        raise ValueError(f"first_occurrence_ids: words must be 2-D, got shape {words.shape}")
    if words.dtype.kind not in "iub" or words.dtype.itemsize > 4:
        raise TypeError(f"first_occurrence_ids: words must be uint32, got {words.dtype}")
    words = np.ascontiguousarray(words, dtype=np.uint32)
    m, w = words.shape
    index = np.empty(m, np.int64)
    rep = np.empty(m, np.int64)
    k = _native.first_occurrence_ids(words, index=index, representative=rep)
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
    values : (m, w) float32 or float64 (integer or bool values compare exactly)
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
    n = int(n_vertices)
    m = len(vertex)
    if values.dtype.kind in "iub":      # integers: equal exactly when their bytes are
        values = values.view(np.uint8).reshape(m, -1)
    elif values.dtype not in (np.float32, np.float64):
        raise TypeError(f"weld_by_vertex: unsupported value dtype {values.dtype}")
    index = np.empty(m, np.int64)
    first = np.empty(n, np.int64)
    extra_corner = np.empty(m, np.int64)
    n_extra = _native.weld_by_vertex(vertex, values, n, index=index, first=first,
                                     extra_corner=extra_corner)
    extra_corner = extra_corner[:n_extra]
    source = np.concatenate([np.arange(n, dtype=np.int64), vertex[extra_corner]])
    corner = np.concatenate([first, extra_corner])
    return index, source, corner

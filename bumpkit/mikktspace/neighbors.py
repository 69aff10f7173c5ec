"""Stage 3: match triangles across shared welded edges.

Reference ``BuildNeighborsFast``: every edge (a -> b) of every non-degenerate
triangle becomes an entry keyed by (min, max) of its welded names; the entries are
sorted by min (quicksort), each run of equal min is sorted by max, and each run of
equal (min, max) by triangle. Walking the entries in that order, an entry whose edge
slot is still free pairs with the first later entry of the same key that runs the
other way (b -> a, consistent winding) and whose slot is also free. So on a
non-manifold edge the lowest-numbered triangles pair first, and triangles with
flipped winding never become neighbours.

The reference's run loops only sort a run when the next one starts, so the *last*
run of equal min (and the last run of equal (min, max)) keep the order the first
quicksort left them in. There, equal keys need not be adjacent and some edges that
should pair do not: the fan around that one vertex can split. bumpkit reproduces
this: every other key is paired from a counting sort (order (key, triangle), O(m)),
and the entries of the last run are placed by replaying the reference's quicksort
(same pivots, same seed) on just the ranges that contain them.

Edge slot k of a triangle is the edge from corner k to corner (k + 1) % 3.
"""

from __future__ import annotations

import numba
import numpy as np

from ._sort import stable_sort as _stable_sort

_SEED = 39871946
_MASK32 = 0xFFFFFFFF


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _last_run_order(key, max_key):
    """Entry ids of the reference's last min-run, in its post-quicksort order."""
    e = key.shape[0]
    k = key.copy()
    ids = np.arange(e)
    cap = 256
    stack = np.empty(3 * cap, np.int64)        # (lo, hi, seed) triples
    stack[0] = 0
    stack[1] = e - 1
    stack[2] = _SEED
    sp = 1
    while sp > 0:
        sp -= 1
        lo = stack[3 * sp]
        hi = stack[3 * sp + 1]
        seed = stack[3 * sp + 2]
        n = hi - lo + 1
        if n < 2:
            continue
        if n == 2:
            if k[lo] > k[hi]:
                tmp = k[lo]
                k[lo] = k[hi]
                k[hi] = tmp
                tmp = ids[lo]
                ids[lo] = ids[hi]
                ids[hi] = tmp
            continue
        # ranges without a last-run entry cannot move one: skip them
        has = False
        for i in range(hi, lo - 1, -1):     # they gather on the right: look there first
            if k[i] == max_key:
                has = True
                break
        if not has:
            continue
        t = seed & 31
        t = ((seed << t) | (seed >> (32 - t))) & _MASK32
        seed = (seed + t + 3) & _MASK32
        mid = k[lo + seed % n]
        il = lo
        ir = hi
        while True:
            while k[il] < mid:
                il += 1
            while k[ir] > mid:
                ir -= 1
            if il <= ir:
                tmp = k[il]
                k[il] = k[ir]
                k[ir] = tmp
                tmp = ids[il]
                ids[il] = ids[ir]
                ids[ir] = tmp
                il += 1
                ir -= 1
            if not il <= ir:
                break
        if sp + 2 > cap:
            grown = np.empty(6 * cap, np.int64)
            for i in range(3 * sp):
                grown[i] = stack[i]
            stack = grown
            cap *= 2
        if lo < ir:
            stack[3 * sp] = lo
            stack[3 * sp + 1] = ir
            stack[3 * sp + 2] = seed
            sp += 1
        if il < hi:
            stack[3 * sp] = il
            stack[3 * sp + 1] = hi
            stack[3 * sp + 2] = seed
            sp += 1
    count = 0
    for i in range(e):
        if key[i] == max_key:
            count += 1
    return ids[e - count:].copy()


@numba.njit(cache=True, nogil=True, error_model="numpy")
def build_neighbors(tw, wc, good, n_ids):
    """Neighbour triangle across each edge slot.

    Parameters
    ----------
    tw : (m, 3) int64 welded ids as vertex numbers (< n_ids), for equality
    wc : (m, 3) int64 the reference's welded names (corner numbers), for ordering
    good : (g,) int64 non-degenerate triangles, ascending

    Returns
    -------
    nb : (m, 3) int64, -1 where the edge has no partner
    """
    m = tw.shape[0]
    nb = np.full((m, 3), -1, np.int64)
    g = good.shape[0]
    e = 3 * g
    if e == 0:
        return nb
    key0, max_key = _edge_keys(wc, good)
    # every key but the last run: counting sort by min vertex, then (max, triangle)
    start, hi, tri, slot = _bucket_entries(tw, good, key0, max_key, n_ids)
    _pair_buckets(tw, nb, tri, slot, hi, start, n_ids)

    # the last run, in the order the reference leaves it
    order = _last_run_order(key0, max_key)
    c = order.shape[0]
    ltri = np.empty(c, np.int64)
    lslot = np.empty(c, np.int64)
    lkey = np.empty(c, np.int64)
    for i in range(c):
        ent = order[i]
        f = good[ent // 3]
        ltri[i] = f
        lslot[i] = ent % 3
        lkey[i] = max(wc[f, ent % 3], wc[f, (ent % 3 + 1) % 3])
    # runs of equal (min, max) are sorted by triangle, except the very last one
    s0 = 0
    for i in range(1, c + 1):
        if i == c or lkey[i] != lkey[s0]:
            if i < c:
                _stable_sort(ltri, lslot, lkey, s0, i)
            s0 = i
    _pair_run(tw, nb, ltri, lslot, lkey, 0, c)
    return nb


_CHUNKS = 4


@numba.njit(cache=True, nogil=True, error_model="numpy", parallel=True)
def _edge_keys(wc, good):
    """min welded name of every edge entry (3 r + slot) and their maximum."""
    g = good.shape[0]
    key0 = np.empty(3 * g, np.int64)
    cmax = np.full(_CHUNKS, -1, np.int64)
    for c in numba.prange(_CHUNKS):
        best = -1
        for r in range(g * c // _CHUNKS, g * (c + 1) // _CHUNKS):
            f = good[r]
            for s in range(3):
                key = min(wc[f, s], wc[f, (s + 1) % 3])
                key0[3 * r + s] = key
                best = max(best, key)
        cmax[c] = best
    return key0, cmax.max()


@numba.njit(cache=True, nogil=True, error_model="numpy", parallel=True)
def _bucket_entries(tw, good, key0, max_key, n_ids):
    """Entries outside the last run, bucketed by their lower welded vertex in
    ascending triangle order (chunks of triangles, counted and filled in parallel)."""
    g = good.shape[0]
    counts = np.zeros((_CHUNKS, n_ids), np.int64)
    for c in numba.prange(_CHUNKS):
        for r in range(g * c // _CHUNKS, g * (c + 1) // _CHUNKS):
            f = good[r]
            for s in range(3):
                if key0[3 * r + s] != max_key:
                    counts[c, min(tw[f, s], tw[f, (s + 1) % 3])] += 1
    start = np.empty(n_ids + 1, np.int64)
    start[0] = 0
    for v in range(n_ids):
        acc = start[v]
        for c in range(_CHUNKS):            # chunk order keeps triangle order per bucket
            n_c = counts[c, v]
            counts[c, v] = acc
            acc += n_c
        start[v + 1] = acc
    total = start[n_ids]
    hi = np.empty(total, np.int64)
    tri = np.empty(total, np.int64)
    slot = np.empty(total, np.int64)
    for c in numba.prange(_CHUNKS):
        fill = counts[c]
        for r in range(g * c // _CHUNKS, g * (c + 1) // _CHUNKS):
            f = good[r]
            for s in range(3):
                if key0[3 * r + s] == max_key:
                    continue
                a = tw[f, s]
                b = tw[f, (s + 1) % 3]
                lo = min(a, b)
                j = fill[lo]
                fill[lo] += 1
                hi[j] = max(a, b)
                tri[j] = f
                slot[j] = s
    return start, hi, tri, slot


@numba.njit(cache=True, nogil=True, error_model="numpy", parallel=True)
def _pair_buckets(tw, nb, tri, slot, hi, start, n_ids):
    """Sort and pair every bucket. Each edge slot lives in exactly one bucket, so
    buckets are independent and run in parallel."""
    n_chunks = min(64, max(1, n_ids // 8192))
    for c in numba.prange(n_chunks):
        for lo in range(n_ids * c // n_chunks, n_ids * (c + 1) // n_chunks):
            s0 = start[lo]
            s1 = start[lo + 1]
            _stable_sort(hi, tri, slot, s0, s1)
            _pair_run(tw, nb, tri, slot, hi, s0, s1)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _pair_run(tw, nb, tri, slot, key, s0, s1):
    """Pair entries s0..s1 in order; only consecutive entries of equal key can pair."""
    for i in range(s0, s1):
        f = tri[i]
        k = slot[i]
        if nb[f, k] != -1:
            continue
        a = tw[f, k]
        b = tw[f, (k + 1) % 3]
        j = i + 1
        while j < s1 and key[j] == key[i]:
            t = tri[j]
            kb = slot[j]
            if tw[t, kb] == b and tw[t, (kb + 1) % 3] == a and nb[t, kb] == -1:
                nb[f, k] = t
                nb[t, kb] = f
                break
            j += 1

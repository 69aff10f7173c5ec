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

import numpy as np

from .... import _native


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
    tw = np.ascontiguousarray(tw, dtype=np.int64)
    wc = np.ascontiguousarray(wc, dtype=np.int64)
    good = np.ascontiguousarray(good, dtype=np.int64)
    m = tw.shape[0]
    nb = np.full((m, 3), -1, np.int64)
    if len(good) == 0:
        return nb
    _native.build_neighbors(tw, wc, good, int(n_ids), nb, m, len(good))
    return nb

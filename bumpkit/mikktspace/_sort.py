"""A small stable sort for numba kernels (numba's own sorts are slow to compile)."""

import numba
import numpy as np


@numba.njit(cache=True, nogil=True, error_model="numpy")
def stable_sort(key, a, b, s0, s1):
    """Sort key[s0:s1] ascending, carrying a and b along, keeping ties in order.

    Insertion sort for the usual handful of entries, bottom-up merge sort for big
    fans (a pole with thousands of triangles).
    """
    n = s1 - s0
    if n <= 32:
        for i in range(s0 + 1, s1):
            k = key[i]
            x = a[i]
            y = b[i]
            j = i - 1
            while j >= s0 and key[j] > k:
                key[j + 1] = key[j]
                a[j + 1] = a[j]
                b[j + 1] = b[j]
                j -= 1
            key[j + 1] = k
            a[j + 1] = x
            b[j + 1] = y
        return
    ks = key[s0:s1].copy()
    as_ = a[s0:s1].copy()
    bs = b[s0:s1].copy()
    kt = np.empty_like(ks)
    at = np.empty_like(as_)
    bt = np.empty_like(bs)
    width = 1
    while width < n:
        for lo in range(0, n, 2 * width):
            mid = min(lo + width, n)
            hi = min(lo + 2 * width, n)
            i = lo
            j = mid
            o = lo
            while i < mid and j < hi:
                if ks[j] < ks[i]:
                    kt[o] = ks[j]
                    at[o] = as_[j]
                    bt[o] = bs[j]
                    j += 1
                else:
                    kt[o] = ks[i]
                    at[o] = as_[i]
                    bt[o] = bs[i]
                    i += 1
                o += 1
            while i < mid:
                kt[o] = ks[i]
                at[o] = as_[i]
                bt[o] = bs[i]
                i += 1
                o += 1
            while j < hi:
                kt[o] = ks[j]
                at[o] = as_[j]
                bt[o] = bs[j]
                j += 1
                o += 1
        ks, kt = kt, ks
        as_, at = at, as_
        bs, bt = bt, bs
        width *= 2
    key[s0:s1] = ks
    a[s0:s1] = as_
    b[s0:s1] = bs

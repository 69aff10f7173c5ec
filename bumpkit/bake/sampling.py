"""Low-discrepancy point sets shared by the texel supersampling and the AO hemisphere."""

from __future__ import annotations

import numpy as np


def hammersley(n: int) -> np.ndarray:
    """(n, 2) float64 Hammersley set: ((i + 0.5) / n, radical_inverse_2(i)) for i < n."""
    i = np.arange(n)
    rad = np.zeros(n)
    bit, k = 0.5, i.copy()
    while k.any():
        rad += bit * (k & 1)
        k >>= 1
        bit *= 0.5
    return np.stack([(i + 0.5) / n, rad], axis=1)

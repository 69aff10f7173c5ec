"""float32 constants for the stage kernels.

The reference does all of its arithmetic in C ``float``; the kernels do the same
(numba keeps float32 op float32 in float32), so decisions that hinge on a sign or
on FLT_MIN (orientation, "group with any") come out identically. A bare Python
float literal would silently promote a kernel's arithmetic to float64.
"""

import numpy as np

ZERO = np.float32(0.0)
ONE = np.float32(1.0)
MINUS_ONE = np.float32(-1.0)
#: FLT_MIN: the reference's ``NotZero(x)`` is ``fabsf(x) > FLT_MIN``.
FLT_MIN = np.float32(np.finfo(np.float32).tiny)
#: cosf(180 deg): the default angular threshold (``genTangSpaceDefault``), i.e. off.
#: Computed as the reference does, cosf((180 * (float)M_PI) / 180) == -1.0f.
THRESHOLD_COS = np.float32(np.cos(np.float32(np.float32(180.0) * np.float32(np.pi) / np.float32(180.0))))

"""Ray casting against a triangle mesh through Embree 4.

Embree builds the acceleration structure and traverses it; bumpkit's C extension
(``bumpkit/csrc/rays.c``) calls it from its own threads, so a batch of rays runs on
every core without the Python interpreter in the loop. The Embree library is the one
the ``embreex`` wheel ships (the binding trimesh uses, a declared dependency): it is
opened by path on first use (:func:`load_embree`), and nothing else of embreex is used.
The C declares Embree 4's ABI itself, so loading asks the library its version and
refuses another major version (``OSError``, one line); the one Embree device of the
process is made there too, with the GIL held, so threads building scenes at once
share it.

Hits are reported as the triangle, Embree's barycentric (u, v) -- the hit point is
(1 - u - v) A + u B + v C -- and the distance along the (unit) direction. Traversal
is watertight (Embree's robust mode): a ray through a shared edge or vertex hits one
of the triangles, never slips between them.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import metadata

import numpy as np

from .. import _native


def embree_library() -> str:
    """The path of the Embree 4 shared library inside the installed ``embreex`` distribution."""
    try:
        files = metadata.distribution("embreex").files or []
    except metadata.PackageNotFoundError:
        raise RuntimeError("baking needs Embree, which the embreex package ships: pip install embreex") from None
    found = sorted(str(f.locate()) for f in files
                   if f.name.startswith("libembree4") and (".so" in f.name or f.name.endswith(".dylib")))
    if not found:
        raise RuntimeError("the installed embreex has no Embree 4 library (libembree4); reinstall it: "
                           "pip install --force-reinstall embreex")
    return found[0]


def load_embree() -> None:
    """Open the Embree library and make its device (once per process; later calls do nothing).

    Raises OSError when the library is not Embree 4 (the major version the C calls).
    """
    _native.embree_load(embree_library())


@dataclass
class Hits:
    """triangle : (k,) int64, -1 where the ray missed; u, v, t : (k,) float32."""

    triangle: np.ndarray
    u: np.ndarray
    v: np.ndarray
    t: np.ndarray

    @property
    def hit(self) -> np.ndarray:
        return self.triangle >= 0


def _rays(origins, directions, tfar):
    o = np.ascontiguousarray(origins, np.float32).reshape(-1, 3)
    d = np.ascontiguousarray(directions, np.float32).reshape(-1, 3)
    if d.shape != o.shape:
        raise ValueError(f"directions {d.shape} do not match origins {o.shape}")
    return o, d, np.ascontiguousarray(np.broadcast_to(np.asarray(tfar, np.float32), (len(o),)))


class RayScene:
    """An Embree scene of one triangle mesh.

    Parameters
    ----------
    positions : (n, 3) float, finite
    triangles : (m, 3) int, indices into positions
    threads : threads tracing a batch of rays; default (None or 0): the C kernels' own count,
        ``BUMPKIT_THREADS`` if set, else the CPUs this process may use (``bumpkit/csrc/bk.h``)
    """

    def __init__(self, positions: np.ndarray, triangles: np.ndarray, *, threads: int | None = None):
        load_embree()
        triangles = np.ascontiguousarray(triangles, np.int32)
        self.n_triangles = len(triangles)
        self.threads = int(threads or 0)
        # Embree keeps copies of both arrays: the scene needs neither afterwards
        self.handle = _native.ray_scene(np.ascontiguousarray(positions, np.float32), triangles)

    def intersect(self, origins: np.ndarray, directions: np.ndarray, tfar: np.ndarray | float) -> Hits:
        """The nearest hit of each ray in [0, tfar].

        origins, directions : (k, 3) float (directions of unit length); tfar : (k,) or scalar.
        ``t`` is tfar where the ray missed.
        """
        o, d, tf = _rays(origins, directions, tfar)
        k = len(o)
        out = Hits(np.empty(k, np.int64), np.empty(k, np.float32), np.empty(k, np.float32),
                   np.empty(k, np.float32))
        _native.ray_intersect(self.handle, o, d, tf, triangle=out.triangle, u=out.u, v=out.v, t=out.t,
                              threads=self.threads)
        return out

    def occluded(self, origins: np.ndarray, directions: np.ndarray, tfar: np.ndarray | float) -> np.ndarray:
        """(k,) bool: whether each ray hits anything in [0, tfar] (any hit, cheaper than nearest)."""
        o, d, tf = _rays(origins, directions, tfar)
        out = np.empty(len(o), bool)
        _native.ray_occluded(self.handle, o, d, tf, blocked=out, threads=self.threads)
        return out

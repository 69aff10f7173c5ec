"""Ray casting against a triangle mesh through Embree (``embreex``, the binding trimesh uses).

Embree builds the acceleration structure and traverses it; this module only
packs arrays for it. ``embreex`` releases the GIL while it traces, so callers
may trace from several threads at once (:func:`worker_count` says how many).
Hits are reported as the triangle, Embree's barycentric (u, v) -- the hit point
is (1 - u - v) A + u B + v C -- and the distance along the (unit) direction.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

#: rays traced per call into Embree (and per task when split over threads)
RAY_CHUNK = 1 << 17


def worker_count() -> int:
    """Threads for ray casting: ``BUMPKIT_THREADS`` if set, else the CPUs this process may use."""
    env = os.environ.get("BUMPKIT_THREADS", "")
    if env.isdigit() and int(env) > 0:
        return int(env)
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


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


class RayScene:
    """An Embree scene of one triangle mesh.

    Parameters
    ----------
    positions : (n, 3) float, finite
    triangles : (m, 3) int, indices into positions
    """

    def __init__(self, positions: np.ndarray, triangles: np.ndarray):
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh

        self._scene = rtcore_scene.EmbreeScene()
        self._mesh = TriangleMesh(scene=self._scene,
                                  vertices=np.ascontiguousarray(positions, np.float32),
                                  indices=np.ascontiguousarray(triangles, np.int32))
        self.n_triangles = int(np.shape(triangles)[0])
        # embreex builds the BVH on the first trace; trace once here, so threads tracing
        # at once never race to build it
        self._run(np.zeros((1, 3), np.float32), np.array([[0.0, 0.0, 1.0]], np.float32), np.zeros(1, np.float32))

    def _run(self, origins, directions, tfar) -> Hits:
        out = self._scene.run(np.ascontiguousarray(origins, np.float32),
                              np.ascontiguousarray(directions, np.float32),
                              dists=np.array(tfar, np.float32), output=1)  # embreex writes to it
        tri = out["primID"].astype(np.int64)
        return Hits(tri, out["u"].astype(np.float32), out["v"].astype(np.float32),
                    out["tfar"].astype(np.float32))

    def intersect(self, origins: np.ndarray, directions: np.ndarray, tfar: np.ndarray | float) -> Hits:
        """The nearest hit of each ray in [0, tfar].

        origins, directions : (k, 3) float (directions of unit length); tfar : (k,) or scalar.
        Batches of more than :data:`RAY_CHUNK` rays are traced in chunks, in order; the
        result does not depend on how they are split. ``t`` is tfar where the ray missed.
        """
        k = len(origins)
        tfar = np.broadcast_to(np.asarray(tfar, np.float32), (k,))
        if k <= RAY_CHUNK:
            return self._run(origins, directions, tfar)
        parts = [self._run(origins[i:i + RAY_CHUNK], directions[i:i + RAY_CHUNK], tfar[i:i + RAY_CHUNK])
                 for i in range(0, k, RAY_CHUNK)]
        return Hits(*(np.concatenate([getattr(p, f) for p in parts]) for f in ("triangle", "u", "v", "t")))

    def occluded(self, origins: np.ndarray, directions: np.ndarray, tfar: np.ndarray | float) -> np.ndarray:
        """(k,) bool: whether each ray hits anything in [0, tfar] (any hit, cheaper than nearest)."""
        k = len(origins)
        tfar = np.broadcast_to(np.asarray(tfar, np.float32), (k,))
        out = np.empty(k, bool)
        for i in range(0, k, RAY_CHUNK):
            r = self._scene.run(np.ascontiguousarray(origins[i:i + RAY_CHUNK], np.float32),
                                np.ascontiguousarray(directions[i:i + RAY_CHUNK], np.float32),
                                dists=np.array(tfar[i:i + RAY_CHUNK], np.float32),
                                query="OCCLUDED")
            out[i:i + RAY_CHUNK] = np.asarray(r) >= 0  # the occluding triangle, or -1
        return out

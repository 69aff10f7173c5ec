"""Tangent frames for tangent-space normal mapping.

Two methods, both pure functions of (positions, normals, uvs, triangles):

``"mikktspace"`` (default)
    The MikkTSpace algorithm, the standard that Blender, Substance, Marmoset and
    xNormal bake normal maps in and that glTF 2.0 tells clients to use when a file
    has no tangents. :mod:`bumpkit.mesh.tangents.mikktspace` ports the reference implementation
    stage by stage; its per-corner output equals the reference's (tested against the
    npm ``mikktspace`` package, the WASM build of the Rust port of mikktspace.c).
``"lengyel"``
    The course's per-vertex formula (:mod:`bumpkit.mesh.tangents.lengyel`): per-triangle T and B
    from the inverse UV matrix, summed per vertex, Gram-Schmidt against N,
    w = sign((N x T) . B), vertices split at handedness changes.

Output is always usable: xyz unit and perpendicular to the unit normal, w exactly
+1 or -1, never NaN or zero. Where the algorithm itself gives no frame (MikkTSpace
leaves zero vectors or its default (1, 0, 0, -1) on corners no group reached:
triangles with no UV area and nothing healthy around them, all-degenerate
meshes), bumpkit builds a valid one and counts the corner in ``n_repaired``:
the frame of a healthy corner of the same welded vertex if there is one, else the
algorithm's own vector made perpendicular to N, else a fixed axis made
perpendicular to N.

Handedness convention (w)
-------------------------
Tangents come out in glTF 2.0's convention: ``bitangent = cross(normal,
tangent.xyz) * tangent.w`` (glTF 2.0 specification, section 3.7.2.1, attribute
TANGENT), the bitangent pointing towards increasing v of a v-up UV layout, i.e.
towards the top of the normal-map image, which is where glTF's normal textures
put +Y ("+Y is up", section 3.9.3).

bumpkit keeps UVs internally v-up (:mod:`bumpkit.conventions`), and MikkTSpace run
on v-up UVs yields exactly that w, so no sign flip happens anywhere here. Tools
that feed MikkTSpace glTF's stored, v-down UVs get the opposite w and negate it
afterwards: glTF-Transform's ``tangents()`` does ``tangentArray[i] *= -1`` citing
KhronosGroup/glTF-Sample-Models issue #174 (packages/functions/src/tangents.ts).
The same result, reached without that flip, is pinned by
``tests/test_tangents.py::test_gltf_w_convention`` (a quad with u along +X and v up
gives (1, 0, 0, +1)) and by comparing with the tangents stored in Khronos's
NormalTangentMirrorTest.glb.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import InputError
from ..weld import weld_by_vertex
from .frame_repair import axis_frames, finish_frames
from .lengyel import lengyel_corner_frames
from .mikktspace import corner_frames

#: the port's bounds (bumpkit/csrc/mikktspace/mikktspace.h): the reference names corners by an int
MAX_TRIANGLES = 2 ** 29
MAX_VERTICES = 2 ** 31

#: Tangent methods offered by :func:`compute_tangents` (and the CLI's ``--method``).
METHODS = ("mikktspace", "lengyel")
DEFAULT_METHOD = "mikktspace"


@dataclass(frozen=True)
class CornerTangents:
    """Per-corner tangents, in the layout of the reference run on the corner list.

    Attributes
    ----------
    tangents : (m, 3, 4) float32
        Corner k of triangle t: (x, y, z, w), xyz unit and perpendicular to the unit
        normal, w exactly +1 or -1.
    n_repaired : int
        Corners where the method gave no valid frame and bumpkit built one.
    welded : (m, 3) int64 or None
        ``mikktspace`` only: for each corner, the vertex that names its weld class
        (corners with equal position, normal and UV share one), None otherwise.
    """

    tangents: np.ndarray
    n_repaired: int
    welded: np.ndarray | None = None


@dataclass(frozen=True)
class TangentResult:
    """Tangents welded back onto an indexed mesh.

    Attributes
    ----------
    tangents : (k, 4) float32
        One per output vertex, glTF convention (see module docstring).
    source_vertex : (k,) int64
        Input vertex of each output vertex: gather every other attribute with it
        (``normals[result.source_vertex]``). Output vertices 0..n-1 are the input
        vertices in order; split copies follow, so k == n and
        ``source_vertex == arange(n)`` when nothing splits.
    triangles : (m, 3) int32
        The input triangles re-indexed onto the output vertices.
    n_repaired : int
        Corners where the method gave no valid frame (see module docstring).
    n_split : int
        Output vertices added by splitting (k - n).
    pose_deltas : list of (k, 3) float32 or None
        With ``poses``: for each pose, its tangents minus ``tangents`` (xyz; the
        TANGENT delta of a glTF morph target), None for a pose given as None.
    distinct : bool
        True when no two output vertices have the same position, normal, UV and
        tangent, so welding the result again would merge nothing. Known for
        ``mikktspace``, whose first stage compares exactly those inputs: it holds
        when no two input vertices used by triangles are equal and every vertex is
        used. False means "not known".
    """

    tangents: np.ndarray
    source_vertex: np.ndarray
    triangles: np.ndarray
    n_repaired: int
    n_split: int = 0
    distinct: bool = False
    pose_deltas: list = ()


def _check_inputs(positions, normals, uvs, triangles, method, name):
    where = f"{name}: " if name else ""
    if method not in METHODS:
        raise InputError(f"{where}unknown tangent method {method!r}; "
                         f"choose one of {', '.join(METHODS)}")
    arrays = {}
    for label, arr, width in (("positions", positions, 3), ("normals", normals, 3),
                              ("uvs", uvs, 2)):
        if arr is None:
            raise InputError(f"{where}{label} missing: tangents need positions, normals "
                             "and UVs")
        a = np.asarray(arr)
        if a.ndim != 2 or a.shape[1] != width or a.dtype.kind not in "fiu":
            raise InputError(f"{where}{label} must be a numeric (n, {width}) array, got "
                             f"shape {a.shape} dtype {a.dtype}")
        a = np.ascontiguousarray(a, dtype=np.float32)
        if not np.isfinite(a).all():      # the row detail only on the error path
            bad = ~np.isfinite(a).all(axis=1)
            raise InputError(f"{where}{label} contain NaN or Inf ({int(bad.sum())} "
                             f"of {len(a)} rows, first at row {int(np.flatnonzero(bad)[0])})")
        arrays[label] = a
    n = len(arrays["positions"])
    for label in ("normals", "uvs"):
        if len(arrays[label]) != n:
            raise InputError(f"{where}{label} has {len(arrays[label])} rows but positions has {n}")
    t = np.asarray(triangles)
    if t.ndim != 2 or t.shape[1] != 3 or t.dtype.kind not in "iu":
        raise InputError(f"{where}triangles must be an integer (m, 3) array, got shape "
                         f"{t.shape} dtype {t.dtype}")
    if len(t) == 0:
        raise InputError(f"{where}no triangles: nothing to compute tangents for")
    if len(t) > MAX_TRIANGLES or n > MAX_VERTICES:
        raise InputError(f"{where}{len(t)} triangles and {n} vertices: MikkTSpace names corners by a "
                         f"32-bit int, so at most {MAX_TRIANGLES} triangles and {MAX_VERTICES} vertices")
    t = np.ascontiguousarray(t, dtype=np.int64)
    lo, hi = int(t.min()), int(t.max())
    if lo < 0 or hi >= n:
        raise InputError(f"{where}triangle indices out of range: [{lo}, {hi}] for {n} vertices")
    return arrays["positions"], arrays["normals"], arrays["uvs"], t


#: Largest magnitudes of positions, UVs and normals the float32 MikkTSpace stages
#: take without overflow: a UV difference (< 2^21) times an edge (< 2^41) summed
#: and squared stays below FLT_MAX (2^128), and so does an edge projected on a
#: normal (< 2^8). Larger inputs are scaled by a power of two first.
_MIKK_RANGE_EXP = {"positions": 40, "uvs": 20, "normals": 8}


def _within_float32_range(a: np.ndarray, exp: int) -> np.ndarray:
    """a, or a scaled by a power of two so that max |a| <= 2**exp when it is larger.

    A power-of-two scale is exact (values that would become subnormal aside):
    equal values stay equal and every direction and sign the tangent stages
    derive is unchanged, only the float32 overflow goes away. Meshes inside the
    range are returned as they are, so their output stays bit for bit the
    reference's.
    """
    top = max(float(a.max(initial=0.0)), -float(a.min(initial=0.0)))  # max |a|, no temporary
    if top <= 2.0 ** exp:
        return a
    shift = int(np.ceil(np.log2(top))) - exp
    return (a * np.float32(2.0 ** -shift)).astype(np.float32)


def corner_tangents(positions, normals, uvs, triangles, *, method: str = DEFAULT_METHOD,
                    name: str | None = None) -> CornerTangents:
    """Tangent of every triangle corner.

    Parameters
    ----------
    positions : (n, 3) float (computed in float32, the reference's precision)
    normals : (n, 3) float, unit length expected. Used as given, as MikkTSpace
        does; the output is still made perpendicular to the normalised normal, and
        a zero normal gets an arbitrary unit tangent.
    uvs : (n, 2) float, v up (bumpkit's internal convention; glTF readers flip v)
    triangles : (m, 3) int, counter-clockwise, indices < n
    method : {"mikktspace", "lengyel"}
    name : str, optional
        Prefix for error messages (e.g. the file and primitive).

    Returns
    -------
    CornerTangents
        ``tangents`` (m, 3, 4) float32, the same layout as the reference run on the
        unindexed corner list ``positions[triangles]`` etc.

    Raises
    ------
    InputError
        Wrong shapes or dtypes, NaN/Inf values, indices out of range, no triangles,
        unknown method. Degenerate geometry is not an error.
    """
    P, N, UV, tri = _check_inputs(positions, normals, uvs, triangles, method, name)

    none_i = np.zeros((0, 3), np.int64)
    if method == "mikktspace":

        fr = corner_frames(_within_float32_range(P, _MIKK_RANGE_EXP["positions"]),
                           _within_float32_range(N, _MIKK_RANGE_EXP["normals"]),
                           _within_float32_range(UV, _MIKK_RANGE_EXP["uvs"]), tri)
        out, bad = finish_frames(N, tri, fr.tangent, fr.bitangent, fr.orient, fr.reached,
                                 fr.welded, True)
        return CornerTangents(out, int(bad.sum()), fr.welded)
    else:

        tangent, w, valid = lengyel_corner_frames(P, N, UV, tri)
        # float32, the precision the MikkTSpace path hands over too; the sums are
        # float64 and only meshes near float32's limits make them too long for
        # float32, so those rows alone are shortened first (their direction kept)
        length = np.sqrt(np.einsum("...i,...i->...", tangent, tangent))
        huge = length > 2.0 ** 100
        if huge.any():
            tangent = tangent.copy()
            tangent[huge] /= length[huge, None]
        out, bad = finish_frames(N, tri, tangent.astype(np.float32),
                                 np.zeros((0, 3, 3), np.float32), w > 0, valid, none_i, False)
    return CornerTangents(out, int(bad.sum()))


def _check_pose(pose, n, k, name):
    where = f"{name}: " if name else ""
    arrays = []
    for label, arr in zip(("positions", "normals"), pose):
        a = np.asarray(arr)
        if a.shape != (n, 3) or a.dtype.kind not in "fiu":
            raise InputError(f"{where}morph pose {k}: {label} must be a numeric ({n}, 3) array, "
                             f"got shape {a.shape} dtype {a.dtype}")
        a = np.ascontiguousarray(a, dtype=np.float32)
        bad = ~np.isfinite(a).all(axis=1)
        if bad.any():
            raise InputError(f"{where}morph pose {k}: {label} contain NaN or Inf ({int(bad.sum())} "
                             f"of {n} rows, first at row {int(np.flatnonzero(bad)[0])})")
        arrays.append(a)
    return arrays


def compute_tangents(positions, normals, uvs, triangles, *, method: str = DEFAULT_METHOD,
                     name: str | None = None, poses=None) -> TangentResult:
    """Tangents per vertex of an indexed mesh, splitting vertices only where needed.

    Runs :func:`corner_tangents`, then welds the corners back: the corners of one
    input vertex share an output vertex when their tangents are equal (always the
    case inside one MikkTSpace group), and vertices split where they differ
    (mirror seams, UV islands sharing a vertex, disconnected fans).

    Parameters
    ----------
    See :func:`corner_tangents`, and:
    poses : list of (positions (n, 3), normals (n, 3)) or None, optional
        Other shapes of the same mesh (morph targets applied at weight 1, normals
        unit), same UVs and triangles. Each gets the tangents of the method run
        on that shape, as ``pose_deltas``: the TANGENT deltas of morph targets,
        defined as the tangents of the morphed mesh minus the base's (what
        Blender's glTF exporter writes with ``export_morph_tangent``). Vertices
        split also where two corners agree in the base but not in a pose, so each
        output vertex is exact in every pose.

    Returns
    -------
    TangentResult
        ``tangents`` (k, 4) float32, ``source_vertex`` (k,) int64, ``triangles``
        (m, 3) int32, ``n_repaired``, ``n_split``, ``pose_deltas``. Vertices no
        triangle uses keep their place and get a valid frame perpendicular to their
        normal (and zero deltas).

    Examples
    --------
    >>> from bumpkit import meshgen
    >>> r = compute_tangents(*meshgen.quad())
    >>> r.tangents[0].tolist(), len(r.tangents), r.n_split
    ([1.0, 0.0, 0.0, 1.0], 4, 0)
    """
    ct = corner_tangents(positions, normals, uvs, triangles, method=method, name=name)

    n = len(positions)
    flat = np.asarray(triangles).reshape(-1)
    corner = ct.tangents.reshape(-1, 4)
    posed = []                        # (pose number, its corner tangents' xyz)
    for j, pose in enumerate(poses or ()):
        if pose is not None:
            P_j, N_j = _check_pose(pose, n, j, name)
            cj = corner_tangents(P_j, N_j, uvs, triangles, method=method, name=name)
            posed.append((j, cj.tangents.reshape(-1, 4)[:, :3]))
    # one output vertex per input vertex and distinct frame in the base and every pose
    key = np.concatenate([corner] + [c for _, c in posed], axis=1) if posed else corner
    index, source, rep = weld_by_vertex(flat, key, n)
    k = len(source)
    tangents = corner[rep]
    unused = rep < 0
    any_unused = bool(unused.any())
    if any_unused:
        tangents[unused] = axis_frames(np.asarray(normals, dtype=np.float32)[source[unused]])
    deltas = [None] * len(poses or ())
    for j, cj in posed:
        d = cj[rep] - tangents[:, :3]
        d[unused] = 0.0
        deltas[j] = d
    # every corner named by its own vertex: no two used vertices are equal in
    # position, normal and UV, and split copies of one vertex differ in tangent
    distinct = (ct.welded is not None and not any_unused
                and np.array_equal(ct.welded.reshape(-1), flat))
    return TangentResult(tangents, source, index.reshape(-1, 3).astype(np.int32),
                         ct.n_repaired, k - n, distinct, deltas)

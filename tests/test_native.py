"""The C kernels: built from the current sources, thread-count independent, fork-safe.

Their outputs are checked where they are used (test_mikktspace.py against the
reference implementation, test_meshio.py, test_weld.py, test_tangents.py); this file
checks the properties every kernel module shares.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "bumpkit"
CSRC = PACKAGE / "csrc"
SOURCES = sorted(CSRC.rglob("*.c")) + sorted(CSRC.rglob("*.h"))


def test_the_kernels_are_one_extension_built_from_every_source():
    """One module, ``bumpkit._native``, built beside the package from ``bumpkit/csrc``;
    no C source anywhere else and no per-kernel extension left over. An extension
    older than a source would test stale code: rebuild with ``pip install -e .``."""
    from bumpkit import _native

    built = Path(_native.__file__)
    assert built.parent == PACKAGE, f"bumpkit._native loaded from {built}, not from {PACKAGE}"
    assert [p for p in PACKAGE.rglob("*.c") if CSRC not in p.parents] == []
    assert [p.name for p in PACKAGE.rglob("*.so") if p != built] == []
    for src in SOURCES:
        assert built.stat().st_mtime >= src.stat().st_mtime, (
            f"{built.name} is older than {src.relative_to(PACKAGE)}: run `pip install -e .`")


def _mesh_and_obj(tmp_path):
    from bumpkit.mesh import meshgen
    from bumpkit.mesh.model import Primitive
    from bumpkit.io.obj import write_obj

    # big enough that every kernel splits its work (>= 65,536 corners, several cells)
    p, n, uv, t = meshgen.height_field(160, 160, mirrored_uv=True)
    obj = tmp_path / "m.obj"
    write_obj(obj, [Primitive(positions=p, triangles=t, normals=n, uvs=uv, name="m")], force=True)
    return (p, n, uv, t), obj


def _run_all(mesh, obj):
    """Every kernel module on one mesh: OBJ parse, MikkTSpace, frame repair, weld."""
    from bumpkit.io.obj import read_obj_fast
    from bumpkit.mesh.tangents.compute import compute_tangents

    prim = read_obj_fast(obj, chunks=8).primitives[0]
    r = compute_tangents(*mesh)
    return [prim.positions, prim.uvs, prim.normals, prim.triangles, r.tangents, r.triangles,
            r.source_vertex]


def test_results_do_not_depend_on_the_thread_count(tmp_path, monkeypatch):
    mesh, obj = _mesh_and_obj(tmp_path)
    runs = []
    for threads in ("1", "2", "5"):
        monkeypatch.setenv("BUMPKIT_THREADS", threads)
        runs.append(_run_all(mesh, obj))
    for other in runs[1:]:
        for a, b in zip(runs[0], other):
            assert a.dtype == b.dtype and a.tobytes() == b.tobytes()


def test_a_forked_child_can_run_the_kernels(tmp_path):
    """multiprocessing's default start method on Linux is fork; a thread pool kept by
    the parent (as OpenMP runtimes keep one) would hang the child's first kernel."""
    script = tmp_path / "fork_child.py"
    script.write_text(textwrap.dedent(f"""
        import multiprocessing as mp, sys
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from pathlib import Path
        from test_native import _mesh_and_obj, _run_all

        MESH, OBJ = _mesh_and_obj(Path({str(tmp_path)!r}))

        def job(_):
            return [a.tobytes() for a in _run_all(MESH, OBJ)]

        if __name__ == "__main__":
            parent = job(0)  # the parent runs every kernel with threads first
            with mp.get_context("fork").Pool(2) as pool:
                children = pool.map_async(job, range(2)).get(timeout=60)
            assert all(c == parent for c in children), "child results differ"
            print("ok")
    """))
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=240,
                          env={**os.environ, "BUMPKIT_THREADS": "2"})
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "ok"


def test_wrong_buffers_are_refused_not_read():
    """The C checks the element type, shape, contiguity and writability of every array
    it is given (here the MikkTSpace entry point: P, N, UV, triangles in; six outputs)."""
    from bumpkit import _native

    def outputs(m=1):
        return dict(tangent=np.zeros((m, 3, 3), np.float32), bitangent=np.zeros((m, 3, 3), np.float32),
                    orient=np.zeros((m, 3), np.bool_), reached=np.zeros((m, 3), np.bool_),
                    welded=np.zeros((m, 3), np.int64), degenerate=np.zeros(m, np.bool_))

    P = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    N = np.tile(np.float32([0, 0, 1]), (3, 1))
    UV = P[:, :2].copy()
    tri = np.array([[0, 1, 2]], np.int64)

    def call(P=P, N=N, UV=UV, tri=tri, **changed):
        return _native.mikktspace(P, N, UV, tri, **{**outputs(), **changed})

    call()  # the well-formed call works
    out = outputs()
    _native.mikktspace(P, N, UV, tri, **out)
    assert np.allclose(out["tangent"][0], [1, 0, 0]) and out["reached"].all()
    with pytest.raises(TypeError):
        call(P=P.astype(np.float64))                 # wrong element type
    with pytest.raises(TypeError):
        call(tri=tri.astype(np.int32))
    with pytest.raises(ValueError):
        call(N=N[:2])                                # fewer normals than positions
    with pytest.raises(ValueError):
        call(tangent=np.zeros((2, 3, 3), np.float32))  # room for two triangles, not one
    with pytest.raises(ValueError):
        call(P=P.reshape(-1))                        # (9,), not (n, 3)
    with pytest.raises(IndexError):
        call(tri=np.array([[0, 1, 3]], np.int64))    # a vertex that does not exist
    with pytest.raises(TypeError):
        _native.mikktspace(P, N, UV, tri)            # the outputs are required
    readonly = np.zeros((1, 3), np.bool_)
    readonly.flags.writeable = False
    with pytest.raises((BufferError, TypeError, ValueError)):
        call(orient=readonly)                        # an output it may not write
    with pytest.raises((BufferError, TypeError, ValueError)):
        call(P=np.zeros((3, 6), np.float32)[:, ::2])  # not contiguous


def _well_formed_calls():
    """One well-formed call per entry point, as (name, positional args, keyword args)."""
    f32, i64 = np.float32, np.int64
    P = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], f32)
    N = np.tile(f32([0, 0, 1]), (3, 1))
    tri = np.array([[0, 1, 2]], i64)
    h = np.zeros((4, 5), f32)
    return [
        ("lengyel_corner_frames", (P, N, P[:, :2].copy(), tri),
         dict(tangent=np.zeros((1, 3, 3)), w=np.zeros((1, 3)), valid=np.zeros((1, 3), np.bool_))),
        ("finish_frames", (N, tri, np.zeros((1, 3, 3), f32), np.ones((1, 3), np.bool_),
                           np.ones((1, 3), np.bool_)),
         dict(out=np.zeros((1, 3, 4), f32), bad=np.zeros((1, 3), np.bool_))),
        ("axis_frames", (N,), dict(out=np.zeros((3, 4), f32))),
        ("first_occurrence_ids", (np.zeros((3, 2), np.uint32),),
         dict(index=np.zeros(3, i64), representative=np.zeros(3, i64))),
        ("weld_by_vertex", (np.zeros(3, i64), np.zeros((3, 2), f32), 1),
         dict(index=np.zeros(3, i64), first=np.zeros(1, i64), extra_corner=np.zeros(3, i64))),
        ("uv_raster", (P[:, :2].astype(np.float64), tri), dict(count=np.zeros((4, 4), np.int32))),
        ("encode_from_height", (h,),
         dict(out=np.zeros((4, 5, 3), np.uint8), rows=np.zeros((5, 4), i64),
              cols=np.zeros(9, i64), mul=127.5, add=128.0, quantize=True, maxval=255.0)),
        ("encode_from_gradient", (h, h), dict(out=np.zeros((4, 5, 3), f32))),
        ("paeth_filter", (np.zeros((4, 6), np.uint8),), dict(out=np.zeros((4, 7), np.uint8), bpp=3)),
        ("obj_index_vertices", (np.zeros(3, i64), np.full(3, -1, i64), np.full(3, -1, i64)),
         dict(inverse=np.zeros(3, np.int32), first=np.zeros(3, i64), n_positions=1)),
    ]


@pytest.mark.parametrize("name, args, kwargs", _well_formed_calls(), ids=lambda v: v if isinstance(v, str) else "")
def test_every_entry_point_checks_its_output_arrays(name, args, kwargs):
    """Every entry point reads the shapes from its arrays: an output of the wrong
    element type, the wrong shape, read-only or not contiguous is refused."""
    from bumpkit import _native

    fn = getattr(_native, name)
    fn(*args, **kwargs)  # the well-formed call works
    key, out = next(iter(kwargs.items()))
    wrong_type = out.astype(np.float64 if out.dtype != np.float64 else np.float32)
    wrong_shapes = [out[..., None]]                    # an extra axis
    if name != "uv_raster":                            # (its count may have any size)
        wrong_shapes.append(np.zeros((out.shape[0] + 1,) + out.shape[1:], out.dtype))
    readonly = out.copy()
    readonly.flags.writeable = False
    strided = np.zeros(out.shape[:-1] + (2 * out.shape[-1],), out.dtype)[..., ::2]
    assert not strided.flags.c_contiguous
    with pytest.raises(TypeError):
        fn(*args, **{**kwargs, key: wrong_type})
    for bad in wrong_shapes:
        with pytest.raises(ValueError):
            fn(*args, **{**kwargs, key: bad})
    for bad in (readonly, strided):
        with pytest.raises((BufferError, TypeError, ValueError)):
            fn(*args, **{**kwargs, key: bad})
    with pytest.raises(TypeError):
        fn(*args, **{k: v for k, v in kwargs.items() if k != key})  # a missing output


def test_obj_parse_is_one_call_and_refuses_what_is_not_bytes():
    from bumpkit import _native

    status, n_colour, arrays = _native.obj_parse(np.frombuffer(b"v 1 2 3\nv 4 5 6\nv 7 8 9\nf 1 2 3\n",
                                                               np.uint8), n_chunks=3)
    assert (status, n_colour) == (0, 0)
    assert np.frombuffer(arrays[0], np.float32).tolist() == [1, 2, 3, 4, 5, 6, 7, 8, 9]
    assert np.frombuffer(arrays[4], np.int64).tolist() == [0, 1, 2]
    with pytest.raises(TypeError):
        _native.obj_parse(np.zeros(4, np.float32))
    with pytest.raises(ValueError):
        _native.obj_parse(np.zeros((2, 2), np.uint8))

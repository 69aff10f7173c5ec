/* bumpkit._native: the one extension module that holds bumpkit's C kernels.
 *
 * The boundary. Whole operations cross it, one call each; every array is a
 * C-contiguous numpy array whose shape the C reads from the buffer and checks
 * (TypeError: element type; ValueError: shape; BufferError: not contiguous, or an
 * output that is not writable). Outputs are allocated by the Python wrapper and
 * passed by keyword; options are keywords. The public Python functions validate
 * the user's input once; the wrappers beside them (named below) only convert and
 * allocate. Every call releases the GIL and starts its own threads (bk.h), and
 * splits its work into a fixed set of tasks, so results never depend on the
 * thread count.
 *
 * mikktspace(positions, normals, uvs, triangles, *, tangent, bitangent, orient,
 *            reached, welded, degenerate)                  mesh/tangents/mikktspace
 *     in: (n, 3) f32, (n, 3) f32, (n, 2) f32, (m, 3) i64 (indices < n, IndexError)
 *     out: (m, 3, 3) f32 x 2, (m, 3) bool x 2, (m, 3) i64, (m,) bool
 *     All six stages of the reference (mikktspace/mikktspace.c).
 * lengyel_corner_frames(positions, normals, uvs, triangles, *, tangent, w, valid)
 *     in: (n, 3), (>= n, 3), (>= n, 2) f32 or f64 each; (m, 3) i64 mesh/tangents/lengyel.py
 *     out: (m, 3, 3) f64, (m, 3) f64, (m, 3) bool
 * finish_frames(normals, triangles, tangent, positive, reached, *, out, bad,
 *               bitangent=None, twins=None, check=False)  mesh/tangents/frame_repair.py
 *     in: (n, 3) f32, (m, 3) i64, (m, 3, 3) f32 or f64, (m, 3) bool x 2;
 *         bitangent (m, 3, 3) f32 or f64, twins (m, 3) i64
 *     out: (m, 3, 4) f32, (m, 3) bool
 * axis_frames(normals, out)   (n, 3) f32 -> (n, 4) f32         mesh/tangents/frame_repair.py
 * first_occurrence_ids(words, *, index, representative) -> k   mesh/weld.py
 *     in: (m, w) u32; out: (m,) i64 x 2
 * weld_by_vertex(vertex, values, n_vertices, *, index, first, extra_corner) -> n_extra
 *     in: (m,) i64, (m, w) f32, f64 or u8 (bytes)               mesh/weld.py
 *     out: (m,) i64, (n_vertices,) i64, (m,) i64
 * encode_from_height(height, out, *, rows, cols, kernel, a, b, sx, sy, mul, add,
 *                    quantize, maxval, amul, aadd)              maps/normalmap_kernels.py
 *     in: (H, W) u8, u16 or f32; rows (5, H) i64; cols (W + 4,) i64
 *     out: (H, W, 3 or 4) u8, u16 or f32. Height -> encoded normal map in one pass.
 * encode_from_gradient(gx, gy, out, *, height=None, sx, sy, mul, add, quantize,
 *                      maxval, amul, aadd)                      maps/normalmap_kernels.py
 *     in: (H, W) f32 x 2 (height (H, W) for a 4-channel out); out as above
 * paeth_filter(rows, out, *, bpp, swap=False)                   io/png.py
 *     in: (H, n) u8; out: (H, n + 1) u8
 * obj_parse(buf, *, n_chunks=1) -> (status, n_colour, (pos, col, tex, nrm, tri_v,
 *           tri_t, tri_n))                                      io/objparse.py
 *     in: (size,) u8 file bytes; out: bytearrays the C sizes and fills (float32
 *     rows of 3, 3, 2, 3; int64 rows of 3), viewed by the wrapper
 * obj_index_vertices(fv, ft, fn, *, n_positions, inverse, first) -> k
 *     in: (c,) i64 x 3; out: (c,) i32, (c,) i64                 io/objparse.py
 *
 * embree_load(path)                                            bake/rays.py
 *     dlopen the Embree 4 library embreex ships (embree.h says why not linked),
 *     refuse another major version, make the process's device
 * embree_info() -> {"version": (major, minor, patch), "devices": n} or None
 * embree_layout() -> {struct: (size, {field: offset})}          tests/test_bake_rays.py
 * ray_scene(positions, triangles) -> capsule                    bake/rays.py
 *     in: (n, 3) f32, (m, 3) i32 (IndexError out of range)
 * ray_intersect(scene, origins, directions, tfar, *, triangle, u, v, t, threads=0)
 *     in: (k, 3) f32 x 2, (k,) f32; out: (k,) i64, (k,) f32 x 3  bake/rays.py
 * ray_occluded(scene, origins, directions, tfar, *, blocked, threads=0)
 *     in: as above; out: (k,) bool                               bake/rays.py
 * uv_raster(uv, triangles, *, offset=(0.5, 0.5), flip=True, triangle=None, bary=None,
 *           count=None, count_eps=RASTER_EDGE_EPS, threads=0) -> covered
 *     in: (n, 2) f64, (m, 3) i64, offset (x, y)      bake/texels.py, mesh/uvraster.py
 *     out: (h, w) i32 with (h, w, 3) f32; in/out: (h, w) i32. The one UV rasteriser
 *     (texels.h); RASTER_EDGE_EPS and RASTER_INTERIOR_EPS are module constants.
 * bake_trace(scene, frame, low_triangles, face_normals, uv, offsets, high_normals,
 *            high_triangles, *, rows=(0, H), front, back, green, cage=None, image,
 *            channels, hits, covered, high_positions=None, ao_dirs=None, ao_distance=0,
 *            ao_lift=0, ao_seed=0, threads=0) -> (samples, missed, overlapping, rays)
 *                                                                bake/highpoly.py
 *     in: (nv, 10) f32, (m, 3) i64, (m, 3) f32, (nv, 2) f64, (s, 2) f64, (nh, 3) f32,
 *         (mh, 3) i32, cage (nv, 3) f32, high_positions (nh, 3) f32, ao_dirs (r, 3) f64;
 *     out: (H, W, c) f32, (H, W) i32, (H, W) bool. A band of rows: its samples
 *     rasterised, traced, the hit normals encoded, occlusion traced, and each texel's
 *     maps averaged.
 * dilate(image, coverage, padding) -> filled                   bake/padding.py
 *     in/out: (h, w, c) f32; in: (h, w) bool. Chart padding, nearest chart texel.
 * height_ao(height, *, rows, cols, offsets, factor, out)     maps/height_ao.py
 *     in: (H, W) f32, (2R + 1, H) i64, (W + 2R,) i64, (D, S, 2) i64, (D, S) f32;
 *     out: (H, W) f32. Horizon-based AO, D directions of S samples each.
 * normal_divergence(texels, *, rows, cols, green, scale, out)  maps/curvature.py
 *     in: (H, W, C >= 3) u8, u16 or f32, (3, H) i64, (3, W) i64; out: (H, W) f32.
 *     Decode, normalise and take the divergence of n_xy in one pass.
 *
 * threads() -> int                                             batch/worker.py, maps/
 *     The threads a call starts in this process (bk_workers: BUMPKIT_THREADS if set,
 *     else the CPUs it may run on): the one figure scipy.fft and a batch's workers use.
 *
 * Each kernel source in this folder exports one method table (bk_NAME_methods);
 * the module's init adds them all.
 */
#include "bk.h"

int bk_texels_constants(PyObject *module); /* texels.c */

extern PyMethodDef bk_objparse_methods[], bk_png_methods[], bk_normalmap_methods[],
    bk_weld_methods[], bk_lengyel_methods[], bk_frame_repair_methods[],
    bk_mikktspace_methods[], bk_rays_methods[], bk_texels_methods[], bk_bake_methods[], bk_dilate_methods[],
    bk_height_ao_methods[], bk_curvature_methods[];

static PyObject *bk_threads(PyObject *self, PyObject *noargs)
{
    (void)self;
    (void)noargs;
    return PyLong_FromLong(bk_workers(BK_MAX_WORKERS));
}

static PyMethodDef bk_native_methods[] = {
    {"threads", bk_threads, METH_NOARGS,
     "threads() -> int: the threads a kernel call starts here (BUMPKIT_THREADS, else the CPUs)"},
    {NULL, NULL, 0, NULL},
};

static PyMethodDef *tables[] = {
    bk_native_methods,
    bk_objparse_methods, bk_png_methods, bk_normalmap_methods, bk_weld_methods,
    bk_lengyel_methods, bk_frame_repair_methods, bk_mikktspace_methods,
    bk_rays_methods, bk_texels_methods, bk_bake_methods, bk_dilate_methods,
    bk_height_ao_methods, bk_curvature_methods,
};

static struct PyModuleDef native_def = {
    PyModuleDef_HEAD_INIT, "bumpkit._native",
    "bumpkit's C kernels (OBJ parsing, PNG filtering, normal-map encoding, welding, UV "
    "rasterising, Lengyel and MikkTSpace tangents, frame repair, ray casting through Embree, "
    "high-poly baking, chart padding, height-field AO, normal-map divergence).",
    -1, NULL, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__native(void)
{
    PyObject *m = PyModule_Create(&native_def);
    if (m == NULL)
        return NULL;
    for (size_t i = 0; i < sizeof(tables) / sizeof(tables[0]); i++) {
        if (PyModule_AddFunctions(m, tables[i]) != 0) {
            Py_DECREF(m);
            return NULL;
        }
    }
    if (bk_texels_constants(m) != 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}

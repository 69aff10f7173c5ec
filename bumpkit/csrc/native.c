/* bumpkit._native: the one extension module that holds bumpkit's C kernels.
 *
 * Each kernel source in this folder exports one method table (bk_NAME_methods);
 * the module's init adds them all. The Python wrappers beside the code that uses
 * them (bumpkit/io/objparse.py, bumpkit/maps/normalmap_kernels.py, ...) are the
 * only callers: they validate and allocate, the C reads the buffers.
 */
#include "bk.h"

extern PyMethodDef bk_objparse_methods[], bk_png_methods[], bk_normalmap_methods[],
    bk_weld_methods[], bk_uvraster_methods[], bk_lengyel_methods[], bk_frame_repair_methods[],
    bk_mikktspace_methods[];

static PyMethodDef *tables[] = {
    bk_objparse_methods, bk_png_methods, bk_normalmap_methods, bk_weld_methods,
    bk_uvraster_methods, bk_lengyel_methods, bk_frame_repair_methods, bk_mikktspace_methods,
};

static struct PyModuleDef native_def = {
    PyModuleDef_HEAD_INIT, "bumpkit._native",
    "bumpkit's C kernels (OBJ parsing, PNG filtering, normal-map encoding, welding, UV "
    "rasterising, Lengyel and MikkTSpace tangents, frame repair).",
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
    return m;
}

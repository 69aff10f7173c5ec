/* Ray casting through Embree 4 (see embree.h for how the library is reached and
 * bake/rays.py for the Python side): one scene per high-poly mesh, kept in a capsule,
 * and single rays traced from bumpkit's own threads. Embree's traversal is
 * deterministic, and every ray writes only its own result, so results do not depend
 * on the thread count. */
#include "bk.h"
#include "embree.h"

#include <dlfcn.h>
#include <stddef.h>
#include <math.h>

bk_rtc_api bk_rtc;
/* The library, its device and the process that made the device. All three are only
 * read and written with the GIL held (embree_load, ray_scene before it lets the GIL
 * go), so two threads never make a device each. */
static void *rtc_handle;
static RTCDevice rtc_device;
static pid_t rtc_device_pid;
static long rtc_devices_made; /* by this process and its parents (a forked child makes its own) */
static int rtc_version[3];

#define RAY_TASK 4096 /* rays per task */
#define SCENE_CAPSULE "bumpkit._native.ray_scene"

/* The device of this process, made on first use; call with the GIL held. A forked child
 * gets a device of its own: the parent's threads are not in it. NULL with RuntimeError
 * set when Embree cannot make one. */
static RTCDevice device_get(void)
{
    if (rtc_device != NULL && rtc_device_pid == getpid())
        return rtc_device;
    /* the device's build threads are the kernels' count (a batch worker's share of the CPUs) */
    char config[32];
    snprintf(config, sizeof config, "threads=%d", bk_workers(BK_MAX_WORKERS));
    RTCDevice d = bk_rtc.NewDevice(config);
    if (d == NULL) {
        PyErr_Format(PyExc_RuntimeError, "Embree could not create a device (error %d)", bk_rtc.GetDeviceError(NULL));
        return NULL;
    }
    rtc_device = d;
    rtc_device_pid = getpid();
    rtc_devices_made++;
    return d;
}

static PyObject *py_embree_load(PyObject *self, PyObject *args)
{
    const char *path;
    if (!PyArg_ParseTuple(args, "s", &path))
        return NULL;
    if (rtc_handle != NULL)
        Py_RETURN_NONE;
    void *h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (h == NULL) {
        PyErr_Format(PyExc_OSError, "cannot load Embree (%s): %s", path, dlerror());
        return NULL;
    }
    bk_rtc_api api;
    struct {
        const char *name;
        void **slot;
    } syms[] = {
        {"rtcNewDevice", (void **)&api.NewDevice},
        {"rtcReleaseDevice", (void **)&api.ReleaseDevice},
        {"rtcGetDeviceProperty", (void **)&api.GetDeviceProperty},
        {"rtcGetDeviceError", (void **)&api.GetDeviceError},
        {"rtcNewScene", (void **)&api.NewScene},
        {"rtcSetSceneFlags", (void **)&api.SetSceneFlags},
        {"rtcCommitScene", (void **)&api.CommitScene},
        {"rtcReleaseScene", (void **)&api.ReleaseScene},
        {"rtcNewGeometry", (void **)&api.NewGeometry},
        {"rtcSetNewGeometryBuffer", (void **)&api.SetNewGeometryBuffer},
        {"rtcCommitGeometry", (void **)&api.CommitGeometry},
        {"rtcAttachGeometry", (void **)&api.AttachGeometry},
        {"rtcReleaseGeometry", (void **)&api.ReleaseGeometry},
        {"rtcIntersect1", (void **)&api.Intersect1},
        {"rtcOccluded1", (void **)&api.Occluded1},
        {"rtcIntersect8", (void **)&api.Intersect8},
        {"rtcOccluded8", (void **)&api.Occluded8},
    };
    for (size_t i = 0; i < sizeof(syms) / sizeof(syms[0]); i++) {
        *syms[i].slot = dlsym(h, syms[i].name);
        if (*syms[i].slot == NULL) {
            PyErr_Format(PyExc_OSError, "%s is not Embree %d: it has no %s", path, BK_EMBREE_MAJOR, syms[i].name);
            dlclose(h);
            return NULL;
        }
    }
    /* the version, from a device of the library (one is needed to ask) */
    RTCDevice d = api.NewDevice(NULL);
    if (d == NULL) {
        PyErr_Format(PyExc_OSError, "Embree (%s) could not create a device (error %d)", path,
                     api.GetDeviceError(NULL));
        dlclose(h);
        return NULL;
    }
    int version[3];
    version[0] = (int)api.GetDeviceProperty(d, BK_RTC_DEVICE_PROPERTY_VERSION_MAJOR);
    version[1] = (int)api.GetDeviceProperty(d, BK_RTC_DEVICE_PROPERTY_VERSION_MINOR);
    version[2] = (int)api.GetDeviceProperty(d, BK_RTC_DEVICE_PROPERTY_VERSION_PATCH);
    if (version[0] != BK_EMBREE_MAJOR) {
        api.ReleaseDevice(d);
        dlclose(h);
        PyErr_Format(PyExc_OSError, "%s is Embree %d.%d.%d; bumpkit's bake calls Embree %d's ABI: install embreex>=4.3,<5",
                     path, version[0], version[1], version[2], BK_EMBREE_MAJOR);
        return NULL;
    }
    bk_rtc = api;
    rtc_handle = h;
    memcpy(rtc_version, version, sizeof(version));
    rtc_device = d; /* the first scene's device */
    rtc_device_pid = getpid();
    rtc_devices_made++;
    Py_RETURN_NONE;
}

/* embree_info() -> {"version": (major, minor, patch), "devices": made so far}, or None
 * before embree_load */
static PyObject *py_embree_info(PyObject *self, PyObject *args)
{
    if (rtc_handle == NULL)
        Py_RETURN_NONE;
    return Py_BuildValue("{s(iii)sl}", "version", rtc_version[0], rtc_version[1], rtc_version[2], "devices",
                         rtc_devices_made);
}

/* embree_layout() -> {"RTCRay": (size, {field: offset}), ...}: the structures as this
 * build declares them (embree.h), for the test that holds them to Embree's headers */
#define FIELD(S, f) #f, (long)offsetof(S, f)
static PyObject *py_embree_layout(PyObject *self, PyObject *args)
{
    return Py_BuildValue(
        "{s(l{slslslslslslslslslslslsl})s(l{slslslslslslslsl})s(l{slsl})"
        "s(l{slslslslslslslslslslslsl})s(l{slslslslslslslsl})s(l{slsl})}",
        "RTCRay", (long)sizeof(struct bk_rtc_ray),
        FIELD(struct bk_rtc_ray, org_x), FIELD(struct bk_rtc_ray, org_y), FIELD(struct bk_rtc_ray, org_z),
        FIELD(struct bk_rtc_ray, tnear), FIELD(struct bk_rtc_ray, dir_x), FIELD(struct bk_rtc_ray, dir_y),
        FIELD(struct bk_rtc_ray, dir_z), FIELD(struct bk_rtc_ray, time), FIELD(struct bk_rtc_ray, tfar),
        FIELD(struct bk_rtc_ray, mask), FIELD(struct bk_rtc_ray, id), FIELD(struct bk_rtc_ray, flags),
        "RTCHit", (long)sizeof(struct bk_rtc_hit),
        FIELD(struct bk_rtc_hit, Ng_x), FIELD(struct bk_rtc_hit, Ng_y), FIELD(struct bk_rtc_hit, Ng_z),
        FIELD(struct bk_rtc_hit, u), FIELD(struct bk_rtc_hit, v), FIELD(struct bk_rtc_hit, primID),
        FIELD(struct bk_rtc_hit, geomID), FIELD(struct bk_rtc_hit, instID),
        "RTCRayHit", (long)sizeof(struct bk_rtc_rayhit),
        FIELD(struct bk_rtc_rayhit, ray), FIELD(struct bk_rtc_rayhit, hit),
        "RTCRay8", (long)sizeof(struct bk_rtc_ray8),
        FIELD(struct bk_rtc_ray8, org_x), FIELD(struct bk_rtc_ray8, org_y), FIELD(struct bk_rtc_ray8, org_z),
        FIELD(struct bk_rtc_ray8, tnear), FIELD(struct bk_rtc_ray8, dir_x), FIELD(struct bk_rtc_ray8, dir_y),
        FIELD(struct bk_rtc_ray8, dir_z), FIELD(struct bk_rtc_ray8, time), FIELD(struct bk_rtc_ray8, tfar),
        FIELD(struct bk_rtc_ray8, mask), FIELD(struct bk_rtc_ray8, id), FIELD(struct bk_rtc_ray8, flags),
        "RTCHit8", (long)sizeof(struct bk_rtc_hit8),
        FIELD(struct bk_rtc_hit8, Ng_x), FIELD(struct bk_rtc_hit8, Ng_y), FIELD(struct bk_rtc_hit8, Ng_z),
        FIELD(struct bk_rtc_hit8, u), FIELD(struct bk_rtc_hit8, v), FIELD(struct bk_rtc_hit8, primID),
        FIELD(struct bk_rtc_hit8, geomID), FIELD(struct bk_rtc_hit8, instID),
        "RTCRayHit8", (long)sizeof(struct bk_rtc_rayhit8),
        FIELD(struct bk_rtc_rayhit8, ray), FIELD(struct bk_rtc_rayhit8, hit));
}
#undef FIELD

static void init_ray(struct bk_rtc_rayhit *rh, const float o[3], const float d[3], float tfar)
{
    memset(rh, 0, sizeof(*rh));
    rh->ray.org_x = o[0];
    rh->ray.org_y = o[1];
    rh->ray.org_z = o[2];
    rh->ray.dir_x = d[0];
    rh->ray.dir_y = d[1];
    rh->ray.dir_z = d[2];
    rh->ray.tfar = tfar;
    rh->ray.mask = 0xFFFFFFFFu;
    rh->hit.geomID = BK_RTC_INVALID_GEOMETRY_ID;
    rh->hit.primID = BK_RTC_INVALID_GEOMETRY_ID;
    rh->hit.instID[0] = BK_RTC_INVALID_GEOMETRY_ID;
}

bk_line_hit bk_first_hit(RTCScene scene, const float o[3], const float dir[3], float tfar)
{
    struct bk_rtc_rayhit rh;
    init_ray(&rh, o, dir, tfar);
    bk_rtc.Intersect1(scene, &rh, NULL);
    bk_line_hit out = {-1, 0.0f, 0.0f, tfar};
    if (rh.hit.geomID != BK_RTC_INVALID_GEOMETRY_ID) {
        out.triangle = rh.hit.primID;
        out.u = rh.hit.u;
        out.v = rh.hit.v;
        out.t = rh.ray.tfar;
    }
    return out;
}

int bk_occluded_from(RTCScene scene, const float o[3], int n, const float (*dirs)[3], float tfar)
{
    int blocked = 0;
    for (int k = 0; k < n; k += 8) {
        struct bk_rtc_ray8 ray; /* every field set below (a memset of it cost more) */
        int valid[8];
        for (int r = 0; r < 8; r++) {
            const int j = k + r < n ? k + r : k; /* idle lanes repeat the first ray, masked off */
            valid[r] = k + r < n ? -1 : 0;
            ray.org_x[r] = o[0];
            ray.org_y[r] = o[1];
            ray.org_z[r] = o[2];
            ray.dir_x[r] = dirs[j][0];
            ray.dir_y[r] = dirs[j][1];
            ray.dir_z[r] = dirs[j][2];
            ray.tnear[r] = 0.0f;
            ray.time[r] = 0.0f;
            ray.tfar[r] = tfar;
            ray.mask[r] = 0xFFFFFFFFu;
            ray.id[r] = (unsigned int)r;
            ray.flags[r] = 0;
        }
        bk_rtc.Occluded8(valid, scene, &ray, NULL);
        for (int r = 0; r < 8 && k + r < n; r++)
            blocked += ray.tfar[r] < 0.0f; /* Embree 4 marks an occluded ray with tfar = -inf */
    }
    return blocked;
}

void bk_hit_distances_from(RTCScene scene, const float o[3], int n, const float (*dirs)[3], float tfar, float *t)
{
    for (int k = 0; k < n; k += 8) {
        struct bk_rtc_rayhit8 rh; /* every field Embree reads set below (no 1 KiB memset) */
        int valid[8];
        for (int r = 0; r < 8; r++) {
            const int j = k + r < n ? k + r : k; /* idle lanes repeat the first ray, masked off */
            valid[r] = k + r < n ? -1 : 0;
            rh.ray.org_x[r] = o[0];
            rh.ray.org_y[r] = o[1];
            rh.ray.org_z[r] = o[2];
            rh.ray.dir_x[r] = dirs[j][0];
            rh.ray.dir_y[r] = dirs[j][1];
            rh.ray.dir_z[r] = dirs[j][2];
            rh.ray.tnear[r] = 0.0f;
            rh.ray.time[r] = 0.0f;
            rh.ray.tfar[r] = tfar;
            rh.ray.mask[r] = 0xFFFFFFFFu;
            rh.ray.id[r] = (unsigned int)r;
            rh.ray.flags[r] = 0;
            rh.hit.geomID[r] = BK_RTC_INVALID_GEOMETRY_ID;
            rh.hit.primID[r] = BK_RTC_INVALID_GEOMETRY_ID;
            rh.hit.instID[0][r] = BK_RTC_INVALID_GEOMETRY_ID;
        }
        bk_rtc.Intersect8(valid, scene, &rh, NULL);
        for (int r = 0; r < 8 && k + r < n; r++)
            t[k + r] = rh.hit.geomID[r] != BK_RTC_INVALID_GEOMETRY_ID ? rh.ray.tfar[r] : tfar;
    }
}

/* rounds a packet goes on past hits between its origins and start points before the
 * lanes still going are finished one by one (stacked layers of surface) */
#define NEAR_SIDE_ROUNDS 4

int bk_nearest_on_line8(RTCScene scene, int n, const float (*p)[3], const float (*dir)[3], int *from_front,
                        float front, float back, bk_line_hit *out)
{
    int traced = 0;
    struct bk_rtc_rayhit8 rh;
    int valid[8];
    float split[8], near_t[8], near_u[8], near_v[8], sign[8];
    unsigned int near_prim[8];
    /* every field Embree reads is set below (no memset of the whole 1 KiB packet: it cost
     * a fifth of this function); the hit's other fields are written by Embree with geomID */
    for (int r = 0; r < 8; r++) {
        const int j = r < n ? r : 0; /* idle lanes repeat the first ray, masked off */
        /* from behind: the origin p - back dir, along dir; from the front: p + front dir,
         * along -dir. Either way the start point p is split along the ray. */
        sign[r] = from_front[j] ? -1.0f : 1.0f;
        split[r] = from_front[j] ? front : back;
        valid[r] = r < n ? -1 : 0;
        rh.ray.org_x[r] = p[j][0] - split[r] * sign[r] * dir[j][0];
        rh.ray.org_y[r] = p[j][1] - split[r] * sign[r] * dir[j][1];
        rh.ray.org_z[r] = p[j][2] - split[r] * sign[r] * dir[j][2];
        rh.ray.dir_x[r] = sign[r] * dir[j][0];
        rh.ray.dir_y[r] = sign[r] * dir[j][1];
        rh.ray.dir_z[r] = sign[r] * dir[j][2];
        rh.ray.tnear[r] = 0.0f;
        rh.ray.tfar[r] = back + front;
        rh.ray.time[r] = 0.0f;
        rh.ray.mask[r] = 0xFFFFFFFFu;
        rh.ray.id[r] = (unsigned int)r;
        rh.ray.flags[r] = 0;
        rh.hit.geomID[r] = BK_RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0][r] = BK_RTC_INVALID_GEOMETRY_ID;
        near_t[r] = -INFINITY;
        near_prim[r] = BK_RTC_INVALID_GEOMETRY_ID;
        out[r] = (bk_line_hit){-1, 0.0f, 0.0f, 0.0f};
    }
    /* Each round: the first hit past tnear. One before the start point is the nearest to
     * it so far on that side: the lane goes on from there; one past it (or none) ends the
     * lane, and the nearer of the two sides wins (at equal distances the one ahead). A ray
     * started on the side away from the surface ends in one round. */
    int active = n;
    for (int round = 0; round < NEAR_SIDE_ROUNDS && active > 0; round++) {
        for (int r = 0; r < 8; r++) {
            if (valid[r]) {
                rh.ray.tfar[r] = back + front;
                rh.hit.geomID[r] = BK_RTC_INVALID_GEOMETRY_ID;
                rh.hit.primID[r] = BK_RTC_INVALID_GEOMETRY_ID;
                rh.hit.instID[0][r] = BK_RTC_INVALID_GEOMETRY_ID;
            }
        }
        bk_rtc.Intersect8(valid, scene, &rh, NULL);
        traced += active;
        for (int r = 0; r < n; r++) {
            if (!valid[r])
                continue;
            const int hit = rh.hit.geomID[r] != BK_RTC_INVALID_GEOMETRY_ID;
            const float t = rh.ray.tfar[r];
            if (hit && t < split[r]) {
                near_t[r] = t;
                near_prim[r] = rh.hit.primID[r];
                near_u[r] = rh.hit.u[r];
                near_v[r] = rh.hit.v[r];
                rh.ray.tnear[r] = nextafterf(t, INFINITY);
                continue;
            }
            valid[r] = 0;
            active--;
            const int near = near_prim[r] != BK_RTC_INVALID_GEOMETRY_ID;
            const float far_d = t - split[r], near_d = split[r] - near_t[r];
            if (hit && (!near || far_d < near_d || (far_d == near_d && sign[r] > 0.0f)))
                out[r] = (bk_line_hit){rh.hit.primID[r], rh.hit.u[r], rh.hit.v[r], sign[r] * far_d};
            else if (near)
                out[r] = (bk_line_hit){near_prim[r], near_u[r], near_v[r], -sign[r] * near_d};
        }
    }
    /* lanes past more layers than that: from the start point, one ray to each side */
    for (int r = 0; r < n && active > 0; r++) {
        if (!valid[r])
            continue;
        const float ahead_dir[3] = {dir[r][0], dir[r][1], dir[r][2]};
        const float behind_dir[3] = {-dir[r][0], -dir[r][1], -dir[r][2]};
        const int near_is_ahead = sign[r] < 0.0f;
        /* the near side holds a hit within near_d: its nearest first, then the other side
         * up to that distance */
        const float near_d = split[r] - near_t[r];
        bk_line_hit hn = bk_first_hit(scene, p[r], near_is_ahead ? ahead_dir : behind_dir, near_d);
        if (hn.triangle < 0)
            hn = (bk_line_hit){near_prim[r], near_u[r], near_v[r], near_d};
        const float other = near_is_ahead ? back : front;
        bk_line_hit hf = bk_first_hit(scene, p[r], near_is_ahead ? behind_dir : ahead_dir,
                                      other < hn.t ? other : hn.t);
        traced += 2;
        const int far_wins = hf.triangle >= 0 && (hf.t < hn.t || (hf.t == hn.t && !near_is_ahead));
        bk_line_hit h = far_wins ? hf : hn;
        h.t = (far_wins ? !near_is_ahead : near_is_ahead) ? h.t : -h.t;
        out[r] = h;
    }
    /* the next packet's rays start on the side away from where these hit */
    for (int r = 0; r < n; r++)
        if (out[r].triangle >= 0)
            from_front[r] = out[r].t < 0.0f;
    return traced;
}

static void scene_free(PyObject *capsule)
{
    RTCScene scene = (RTCScene)PyCapsule_GetPointer(capsule, SCENE_CAPSULE);
    if (scene != NULL && bk_rtc.ReleaseScene != NULL)
        bk_rtc.ReleaseScene(scene);
}

RTCScene bk_scene_from(PyObject *capsule)
{
    if (!PyCapsule_IsValid(capsule, SCENE_CAPSULE)) {
        PyErr_SetString(PyExc_TypeError, "scene: not a ray_scene");
        return NULL;
    }
    return (RTCScene)PyCapsule_GetPointer(capsule, SCENE_CAPSULE);
}

/* ray_scene(positions, triangles) -> capsule: the Embree scene of one triangle mesh,
 * robust (watertight) traversal. */
static PyObject *py_ray_scene(PyObject *self, PyObject *args, PyObject *kwargs)
{
    static char *kwlist[] = {"positions", "triangles", NULL};
    PyObject *o_pos, *o_tri;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OO", kwlist, &o_pos, &o_tri))
        return NULL;
    if (rtc_handle == NULL) {
        PyErr_SetString(PyExc_RuntimeError, "ray_scene: Embree is not loaded (embree_load)");
        return NULL;
    }
    bk_args a = {.n = 0};
    Py_ssize_t sp[2], st[2];
    const float *pos = bk_array(&a, o_pos, BK_F32, 0, "positions", 2, BK_SHAPE(BK_ANY, 3), sp);
    const int32_t *tri = pos ? bk_array(&a, o_tri, BK_I32, 0, "triangles", 2, BK_SHAPE(BK_ANY, 3), st)
                             : NULL;
    if (tri == NULL) {
        bk_release(&a);
        return NULL;
    }
    const int64_t n = sp[0], m = st[0];
    if (n >= INT32_MAX || m >= INT32_MAX) {
        bk_release(&a);
        PyErr_SetString(PyExc_ValueError, "ray_scene: too many vertices or triangles");
        return NULL;
    }
    for (int64_t i = 0; i < 3 * m; i++) {
        if (tri[i] < 0 || tri[i] >= n) {
            bk_release(&a);
            PyErr_SetString(PyExc_IndexError, "ray_scene: vertex index out of range");
            return NULL;
        }
    }
    RTCScene scene = NULL;
    int err = 0;
    RTCDevice device = device_get(); /* with the GIL held: one device per process */
    if (device == NULL) {
        bk_release(&a);
        return NULL;
    }
    Py_BEGIN_ALLOW_THREADS
    {
        scene = bk_rtc.NewScene(device);
        RTCGeometry g = scene ? bk_rtc.NewGeometry(device, BK_RTC_GEOMETRY_TYPE_TRIANGLE) : NULL;
        float *vb = g ? bk_rtc.SetNewGeometryBuffer(g, BK_RTC_BUFFER_TYPE_VERTEX, 0, BK_RTC_FORMAT_FLOAT3,
                                                    3 * sizeof(float), (size_t)(n > 0 ? n : 1))
                      : NULL;
        uint32_t *ib = vb ? bk_rtc.SetNewGeometryBuffer(g, BK_RTC_BUFFER_TYPE_INDEX, 0, BK_RTC_FORMAT_UINT3,
                                                        3 * sizeof(uint32_t), (size_t)m)
                          : NULL;
        if (ib != NULL || (vb != NULL && m == 0)) {
            memset(vb, 0, 3 * sizeof(float));
            memcpy(vb, pos, (size_t)n * 3 * sizeof(float));
            if (m > 0)
                memcpy(ib, tri, (size_t)m * 3 * sizeof(uint32_t));
            bk_rtc.SetSceneFlags(scene, BK_RTC_SCENE_FLAG_ROBUST);
            bk_rtc.CommitGeometry(g);
            bk_rtc.AttachGeometry(scene, g);
            bk_rtc.ReleaseGeometry(g);
            bk_rtc.CommitScene(scene);
        } else if (g != NULL) {
            bk_rtc.ReleaseGeometry(g);
        }
        err = bk_rtc.GetDeviceError(device);
        if ((err != 0 || (ib == NULL && m > 0)) && scene != NULL) {
            bk_rtc.ReleaseScene(scene);
            scene = NULL;
        }
    }
    Py_END_ALLOW_THREADS
    bk_release(&a);
    if (scene == NULL) {
        if (err == 2 /* RTC_ERROR_OUT_OF_MEMORY */)
            return PyErr_NoMemory();
        PyErr_Format(PyExc_RuntimeError, "Embree could not build the scene (error %d)", err);
        return NULL;
    }
    PyObject *cap = PyCapsule_New(scene, SCENE_CAPSULE, scene_free);
    if (cap == NULL)
        bk_rtc.ReleaseScene(scene);
    return cap;
}

typedef struct {
    RTCScene scene;
    const float *org, *dir, *tfar;
    int64_t k;
    int64_t *triangle;
    float *u, *v, *t;
    bool *blocked;
} rays_args;

static int intersect_task(void *ctx, int64_t task, int worker)
{
    (void)worker;
    const rays_args *A = (const rays_args *)ctx;
    int64_t end = (task + 1) * RAY_TASK < A->k ? (task + 1) * RAY_TASK : A->k;
    for (int64_t i = task * RAY_TASK; i < end; i++) {
        bk_line_hit h = bk_first_hit(A->scene, A->org + 3 * i, A->dir + 3 * i, A->tfar[i]);
        A->triangle[i] = h.triangle;
        A->u[i] = h.u;
        A->v[i] = h.v;
        A->t[i] = h.t;
    }
    return 0;
}

static int occluded_task(void *ctx, int64_t task, int worker)
{
    (void)worker;
    const rays_args *A = (const rays_args *)ctx;
    int64_t end = (task + 1) * RAY_TASK < A->k ? (task + 1) * RAY_TASK : A->k;
    for (int64_t i = task * RAY_TASK; i < end; i++) {
        struct bk_rtc_rayhit rh;
        init_ray(&rh, A->org + 3 * i, A->dir + 3 * i, A->tfar[i]);
        bk_rtc.Occluded1(A->scene, &rh.ray, NULL);
        A->blocked[i] = rh.ray.tfar < 0.0f; /* Embree 4 marks an occluded ray with tfar = -inf */
    }
    return 0;
}

/* ray_intersect(scene, origins, directions, tfar, *, triangle, u, v, t, threads=0) and
 * ray_occluded(scene, origins, directions, tfar, *, blocked, threads=0) */
static PyObject *rays_call(PyObject *args, PyObject *kwargs, int occluded)
{
    static char *kw_hit[] = {"scene", "origins", "directions", "tfar", "triangle", "u", "v", "t",
                             "threads", NULL};
    static char *kw_occ[] = {"scene", "origins", "directions", "tfar", "blocked", "threads", NULL};
    PyObject *o_scene, *o_org, *o_dir, *o_tfar, *o_tri = NULL, *o_u = NULL, *o_v = NULL, *o_t = NULL,
                                                 *o_blocked = NULL;
    int threads = 0;
    int ok = occluded ? PyArg_ParseTupleAndKeywords(args, kwargs, "OOOO|$Oi", kw_occ, &o_scene, &o_org,
                                                    &o_dir, &o_tfar, &o_blocked, &threads)
                      : PyArg_ParseTupleAndKeywords(args, kwargs, "OOOO|$OOOOi", kw_hit, &o_scene, &o_org,
                                                    &o_dir, &o_tfar, &o_tri, &o_u, &o_v, &o_t, &threads);
    if (!ok)
        return NULL;
    PyObject *outs[] = {o_tri, o_u, o_v, o_t};
    const char *names[] = {"triangle", "u", "v", "t"};
    if (occluded ? !bk_required(&o_blocked, (const char *const[]){"blocked"}, 1, "ray_occluded")
                 : !bk_required(outs, names, 4, "ray_intersect"))
        return NULL;
    rays_args A = {0};
    if ((A.scene = bk_scene_from(o_scene)) == NULL)
        return NULL;
    bk_args a = {.n = 0};
    Py_ssize_t s[2];
    ok = (A.org = bk_array(&a, o_org, BK_F32, 0, "origins", 2, BK_SHAPE(BK_ANY, 3), s)) != NULL;
    A.k = ok ? s[0] : 0;
    ok = ok && (A.dir = bk_array(&a, o_dir, BK_F32, 0, "directions", 2, BK_SHAPE(A.k, 3), NULL));
    ok = ok && (A.tfar = bk_array(&a, o_tfar, BK_F32, 0, "tfar", 1, BK_SHAPE(A.k), NULL));
    if (occluded) {
        ok = ok && (A.blocked = bk_array(&a, o_blocked, BK_BOOL, 1, "blocked", 1, BK_SHAPE(A.k), NULL));
    } else {
        ok = ok && (A.triangle = bk_array(&a, o_tri, BK_I64, 1, "triangle", 1, BK_SHAPE(A.k), NULL));
        ok = ok && (A.u = bk_array(&a, o_u, BK_F32, 1, "u", 1, BK_SHAPE(A.k), NULL));
        ok = ok && (A.v = bk_array(&a, o_v, BK_F32, 1, "v", 1, BK_SHAPE(A.k), NULL));
        ok = ok && (A.t = bk_array(&a, o_t, BK_F32, 1, "t", 1, BK_SHAPE(A.k), NULL));
    }
    if (!ok) {
        bk_release(&a);
        return NULL;
    }
    int64_t n_tasks = (A.k + RAY_TASK - 1) / RAY_TASK;
    Py_BEGIN_ALLOW_THREADS
    bk_parallel_for(n_tasks, threads > 0 ? threads : bk_workers(n_tasks),
                    occluded ? occluded_task : intersect_task, &A);
    Py_END_ALLOW_THREADS
    return bk_done(&a, 0);
}

static PyObject *py_ray_intersect(PyObject *self, PyObject *args, PyObject *kwargs)
{
    return rays_call(args, kwargs, 0);
}

static PyObject *py_ray_occluded(PyObject *self, PyObject *args, PyObject *kwargs)
{
    return rays_call(args, kwargs, 1);
}

PyMethodDef bk_rays_methods[] = {
    {"embree_load", (PyCFunction)py_embree_load, METH_VARARGS,
     "embree_load(path): open the Embree 4 shared library at path (once per process); OSError for "
     "another major version"},
    {"embree_info", (PyCFunction)py_embree_info, METH_NOARGS,
     "embree_info() -> {'version': (major, minor, patch), 'devices': n}, None before embree_load"},
    {"embree_layout", (PyCFunction)py_embree_layout, METH_NOARGS,
     "embree_layout() -> {struct: (size, {field: offset})} of the Embree structures as declared here"},
    {"ray_scene", (PyCFunction)(void (*)(void))py_ray_scene, METH_VARARGS | METH_KEYWORDS,
     "ray_scene(positions, triangles) -> the Embree scene of a triangle mesh"},
    {"ray_intersect", (PyCFunction)(void (*)(void))py_ray_intersect, METH_VARARGS | METH_KEYWORDS,
     "ray_intersect(scene, origins, directions, tfar, *, triangle, u, v, t, threads=0)"},
    {"ray_occluded", (PyCFunction)(void (*)(void))py_ray_occluded, METH_VARARGS | METH_KEYWORDS,
     "ray_occluded(scene, origins, directions, tfar, *, blocked, threads=0)"},
    {NULL, NULL, 0, NULL}};

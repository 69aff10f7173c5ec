/* The part of Embree 4's C API that bumpkit calls, and the table it is reached through.
 *
 * bumpkit does not link Embree: the library comes from the embreex wheel (the binding
 * trimesh uses, a declared dependency), which ships Embree 4 as a shared library.
 * rays.c opens that file with dlopen (the Python side finds it: bake/rays.py) and
 * looks up the functions below, so the extension builds and imports without Embree
 * and only a bake needs it. The declarations follow Embree 4's public headers
 * (include/embree4/rtcore_*.h, Apache-2.0); only the types and fields used here are
 * declared. The hit structure is padded past its last field: Embree builds with more
 * instance levels (RTC_MAX_INSTANCE_LEVEL_COUNT) or instance arrays write further
 * into it, never before.
 *
 * Nothing checks these declarations against the library at link time, so embree_load
 * asks the library its version (rtcGetDeviceProperty) and refuses any major version
 * but BK_EMBREE_MAJOR: a new major version may change this ABI. The layout of the
 * structures is pinned by tests/test_bake_rays.py against Embree 4's headers (read
 * through embree_layout in rays.c).
 */
#ifndef BUMPKIT_EMBREE_H
#define BUMPKIT_EMBREE_H

#include "bk.h"

typedef struct RTCDeviceTy *RTCDevice;
typedef struct RTCSceneTy *RTCScene;
typedef struct RTCGeometryTy *RTCGeometry;

enum { BK_RTC_GEOMETRY_TYPE_TRIANGLE = 0 };
enum { BK_RTC_BUFFER_TYPE_INDEX = 0, BK_RTC_BUFFER_TYPE_VERTEX = 1 };
enum { BK_RTC_FORMAT_UINT3 = 0x5003, BK_RTC_FORMAT_FLOAT3 = 0x9003 };
enum { BK_RTC_SCENE_FLAG_ROBUST = 1 << 2 };
/* enum RTCDeviceProperty (rtcore_device.h) */
enum { BK_RTC_DEVICE_PROPERTY_VERSION_MAJOR = 1, BK_RTC_DEVICE_PROPERTY_VERSION_MINOR = 2,
       BK_RTC_DEVICE_PROPERTY_VERSION_PATCH = 3 };
/* the one major version whose ABI this header declares */
#define BK_EMBREE_MAJOR 4
#define BK_RTC_INVALID_GEOMETRY_ID ((unsigned int)-1)

struct __attribute__((aligned(16))) bk_rtc_ray {
    float org_x, org_y, org_z, tnear;
    float dir_x, dir_y, dir_z, time;
    float tfar;
    unsigned int mask, id, flags;
};

struct __attribute__((aligned(16))) bk_rtc_hit {
    float Ng_x, Ng_y, Ng_z;
    float u, v;
    unsigned int primID, geomID;
    unsigned int instID[1];
    unsigned int reserved[15]; /* room for more instance levels (see above) */
};

struct bk_rtc_rayhit {
    struct bk_rtc_ray ray;
    struct bk_rtc_hit hit;
};

/* packets of 8: structures of arrays (RTCRayHit8) */
struct __attribute__((aligned(32))) bk_rtc_ray8 {
    float org_x[8], org_y[8], org_z[8], tnear[8];
    float dir_x[8], dir_y[8], dir_z[8], time[8];
    float tfar[8];
    unsigned int mask[8], id[8], flags[8];
};

struct __attribute__((aligned(32))) bk_rtc_hit8 {
    float Ng_x[8], Ng_y[8], Ng_z[8];
    float u[8], v[8];
    unsigned int primID[8], geomID[8];
    unsigned int instID[1][8];
    unsigned int reserved[15][8]; /* room for more instance levels (see above) */
};

struct bk_rtc_rayhit8 {
    struct bk_rtc_ray8 ray;
    struct bk_rtc_hit8 hit;
};

typedef struct {
    RTCDevice (*NewDevice)(const char *config);
    void (*ReleaseDevice)(RTCDevice device);
    ssize_t (*GetDeviceProperty)(RTCDevice device, int prop);
    int (*GetDeviceError)(RTCDevice device);
    RTCScene (*NewScene)(RTCDevice device);
    void (*SetSceneFlags)(RTCScene scene, int flags);
    void (*CommitScene)(RTCScene scene);
    void (*ReleaseScene)(RTCScene scene);
    RTCGeometry (*NewGeometry)(RTCDevice device, int type);
    void *(*SetNewGeometryBuffer)(RTCGeometry geometry, int type, unsigned int slot, int format,
                                  size_t byte_stride, size_t item_count);
    void (*CommitGeometry)(RTCGeometry geometry);
    unsigned int (*AttachGeometry)(RTCScene scene, RTCGeometry geometry);
    void (*ReleaseGeometry)(RTCGeometry geometry);
    void (*Intersect1)(RTCScene scene, struct bk_rtc_rayhit *rayhit, void *args);
    void (*Occluded1)(RTCScene scene, struct bk_rtc_ray *ray, void *args);
    void (*Intersect8)(const int *valid, RTCScene scene, struct bk_rtc_rayhit8 *rayhit, void *args);
    void (*Occluded8)(const int *valid, RTCScene scene, struct bk_rtc_ray8 *ray, void *args);
} bk_rtc_api;

/* filled by embree_load (rays.c); all NULL before */
extern bk_rtc_api bk_rtc;

/* The scene inside a ray_scene capsule, or NULL with TypeError set. */
RTCScene bk_scene_from(PyObject *capsule);

/* A hit along a line: triangle (-1: none), Embree's barycentrics (u, v), and the signed
 * distance from the start point (positive along the direction). */
typedef struct {
    int64_t triangle;
    float u, v, t;
} bk_line_hit;

/* For each of n <= 8 start points p: the hit nearest to p on the segment p + s dir, s in
 * [-back, front] (dir of unit length), its t the signed distance s; at equal distances
 * the hit ahead (s > 0) wins. Traced as Embree packets from p - back dir along dir, or,
 * where from_front[r], from p + front dir along -dir, going on past hits between the
 * origin and p: the answer does not depend on from_front (up to rounding), the cost
 * does, as a ray started on the side away from the surface ends at its first hit. On
 * return from_front holds the side each lane's hit was on (1: behind p), the guess for
 * the next packet of neighbouring start points. Returns the rays traced. */
int bk_nearest_on_line8(RTCScene scene, int n, const float (*p)[3], const float (*dir)[3], int *from_front,
                        float front, float back, bk_line_hit *out);

/* Whether each of n rays from one origin along dirs[r] (unit) hits anything in [0, tfar]:
 * blocked[r]. Traced as Embree packets of 8 (one origin: coherent). Returns the blocked. */
int bk_occluded_from(RTCScene scene, const float o[3], int n, const float (*dirs)[3], float tfar);

/* The distance to the first hit of each of n rays from one origin along dirs[r] (unit), or
 * tfar where it hits nothing in [0, tfar]: t[r]. Traced as Embree packets of 8. */
void bk_hit_distances_from(RTCScene scene, const float o[3], int n, const float (*dirs)[3], float tfar, float *t);

/* The first hit of the ray o + s dir, s in [0, tfar]. */
bk_line_hit bk_first_hit(RTCScene scene, const float o[3], const float dir[3], float tfar);

#endif

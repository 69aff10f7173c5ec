/* Shared helpers for bumpkit's C kernels: buffer arguments, a stable sort, threads.
 *
 * Every kernel module follows one pattern: the Python wrapper (the .py module of
 * the same name) validates and allocates numpy arrays; the C function receives
 * them through the buffer protocol, checks item size and length, releases the
 * GIL and runs plain C loops, on several threads where the work splits
 * (bk_parallel_for below). Arithmetic that the reference does in float stays in
 * float: build with -ffp-contract=off and never -ffast-math, and write float
 * constants with an f suffix.
 */
#ifndef BUMPKIT_BK_H
#define BUMPKIT_BK_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <stdbool.h>
#include <string.h>
#ifdef __linux__
#include <sys/mman.h>
#endif

/* element types a buffer argument may have (numpy dtype -> struct format char) */
enum bk_type { BK_F32, BK_F64, BK_I64, BK_I32, BK_BOOL, BK_U8, BK_U32, BK_U16 };

static inline int bk_format_ok(const char *fmt, enum bk_type t)
{
    if (fmt == NULL)
        return t == BK_U8;
    while (*fmt == '<' || *fmt == '=' || *fmt == '@' || *fmt == '!' || *fmt == '>')
        fmt++;
    char c = fmt[0];
    if (fmt[0] == '\0' || fmt[1] != '\0')
        return 0;
    switch (t) {
    case BK_F32: return c == 'f';
    case BK_F64: return c == 'd';
    case BK_I64: return (c == 'l' || c == 'q') && sizeof(long) == 8 ? 1 : c == 'q';
    case BK_I32: return c == 'i' || (c == 'l' && sizeof(long) == 4);
    case BK_BOOL: return c == '?';
    case BK_U8: return c == 'B';
    case BK_U32: return c == 'I' || (c == 'L' && sizeof(long) == 4);
    case BK_U16: return c == 'H';
    }
    return 0;
}

static inline Py_ssize_t bk_itemsize(enum bk_type t)
{
    switch (t) {
    case BK_F32: case BK_I32: case BK_U32: return 4;
    case BK_U16: return 2;
    case BK_F64: case BK_I64: return 8;
    default: return 1;
    }
}

/* Get a C-contiguous buffer of at least min_items elements of type t.
 * Returns the data pointer, or NULL with a Python exception set. */
static inline void *bk_buffer(PyObject *obj, Py_buffer *view, enum bk_type t, Py_ssize_t min_items,
                              int writable, const char *name)
{
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) != 0) {
        view->obj = NULL;
        return NULL;
    }
    if (view->itemsize != bk_itemsize(t) || !bk_format_ok(view->format, t)) {
        PyErr_Format(PyExc_TypeError, "%s: wrong element type (format %s)", name,
                     view->format ? view->format : "B");
        PyBuffer_Release(view);
        view->obj = NULL;
        return NULL;
    }
    if (view->len / view->itemsize < min_items) {
        PyErr_Format(PyExc_ValueError, "%s: %zd elements, need at least %zd", name,
                     view->len / view->itemsize, min_items);
        PyBuffer_Release(view);
        view->obj = NULL;
        return NULL;
    }
    return view->buf;
}

/* A fixed set of buffer arguments released together (bk_release, or bk_done at the
 * end of a call). */
#define BK_MAX_BUFFERS 24
typedef struct {
    Py_buffer views[BK_MAX_BUFFERS];
    int n;
} bk_args;

static inline void *bk_in(bk_args *a, PyObject *obj, enum bk_type t, Py_ssize_t min_items, const char *name)
{
    return bk_buffer(obj, &a->views[a->n++], t, min_items, 0, name);
}

static inline void *bk_out(bk_args *a, PyObject *obj, enum bk_type t, Py_ssize_t min_items, const char *name)
{
    return bk_buffer(obj, &a->views[a->n++], t, min_items, 1, name);
}

static inline void bk_release(bk_args *a)
{
    for (int i = 0; i < a->n; i++)
        if (a->views[i].obj != NULL)
            PyBuffer_Release(&a->views[i]);
    a->n = 0;
}

/* Array arguments with their shape read from the buffer: a C-contiguous array of
 * element type t with exactly ndim axes (at most 3); want[i] >= 0 requires that
 * length along axis i, BK_ANY accepts any length. The lengths are stored in got
 * (may be NULL). Returns the data pointer, or NULL with the exception set:
 * TypeError for the element type, ValueError for the shape, BufferError (from
 * numpy) for an array that is not contiguous or, for outputs, not writable. */
#define BK_ANY (-1)

static inline void *bk_array(bk_args *a, PyObject *obj, enum bk_type t, int writable,
                             const char *name, int ndim, const Py_ssize_t *want, Py_ssize_t *got)
{
    if (a->n >= BK_MAX_BUFFERS) {
        PyErr_SetString(PyExc_SystemError, "bk_array: too many buffer arguments");
        return NULL;
    }
    Py_buffer *view = &a->views[a->n++];
    void *data = bk_buffer(obj, view, t, 0, writable, name);
    if (data == NULL)
        return NULL;
    int ok = view->ndim == ndim;
    for (int i = 0; ok && i < ndim; i++)
        ok = want[i] < 0 || view->shape[i] == want[i];
    if (!ok) {
        char shape[96] = "", expected[96] = "";
        for (int i = 0; i < view->ndim && i < 4; i++)
            snprintf(shape + strlen(shape), sizeof(shape) - strlen(shape), i ? ", %zd" : "%zd",
                     view->shape[i]);
        for (int i = 0; i < ndim; i++) {
            if (want[i] < 0)
                snprintf(expected + strlen(expected), sizeof(expected) - strlen(expected),
                         i ? ", any" : "any");
            else
                snprintf(expected + strlen(expected), sizeof(expected) - strlen(expected),
                         i ? ", %zd" : "%zd", want[i]);
        }
        PyErr_Format(PyExc_ValueError, "%s: shape (%s), expected (%s)", name, shape, expected);
        PyBuffer_Release(view);
        view->obj = NULL;
        return NULL;
    }
    for (int i = 0; got != NULL && i < ndim; i++)
        got[i] = view->shape[i];
    return data;
}

#define BK_SHAPE(...) ((const Py_ssize_t[]){__VA_ARGS__})

/* The element type of a float array argument, BK_F32 or BK_F64 (for kernels that
 * take either); -1 with TypeError set otherwise. */
static inline int bk_float_type(PyObject *obj, const char *name)
{
    Py_buffer v;
    if (PyObject_GetBuffer(obj, &v, PyBUF_RECORDS_RO) != 0)
        return -1;
    int t = v.itemsize == 4 && bk_format_ok(v.format, BK_F32)   ? BK_F32
            : v.itemsize == 8 && bk_format_ok(v.format, BK_F64) ? BK_F64
                                                                : -1;
    PyBuffer_Release(&v);
    if (t < 0)
        PyErr_Format(PyExc_TypeError, "%s: must be float32 or float64", name);
    return t;
}

/* Keyword-only outputs are parsed as optional (PyArg's rule) but are required:
 * TypeError naming the first one missing. */
static inline int bk_required(PyObject *const *objs, const char *const *names, int n,
                              const char *func)
{
    for (int i = 0; i < n; i++) {
        if (objs[i] == NULL) {
            PyErr_Format(PyExc_TypeError, "%s: missing the keyword argument %s", func, names[i]);
            return 0;
        }
    }
    return 1;
}

/* Output and scratch buffers of 4 MiB and more ask for transparent huge pages, as
 * numpy does for its own arrays on Linux: buffers that used to be numpy arrays cost
 * the same to first touch (tens of MB in 4 KiB pages cost more than the loops). */
static inline void bk_hint_huge(void *p, size_t bytes)
{
#ifdef MADV_HUGEPAGE
    if (p == NULL || bytes < ((size_t)1 << 22))
        return;
    uintptr_t lo = ((uintptr_t)p + 4095) & ~(uintptr_t)4095;
    uintptr_t hi = ((uintptr_t)p + bytes) & ~(uintptr_t)4095;
    if (hi > lo)
        madvise((void *)lo, hi - lo, MADV_HUGEPAGE); /* a hint: failure is harmless */
#else
    (void)p;
    (void)bytes;
#endif
}

/* Kernel status codes: >= 0 success (a count, for kernels that return one),
 * -1 scratch memory could not be allocated, -2 an index argument out of range. */
#define BK_NO_MEMORY (-1)
#define BK_OUT_OF_RANGE (-2)

/* The end of a call: release the buffers and turn a failed status into the Python
 * exception (MemoryError, or range_exc with range_msg). Returns 0 on success, -1
 * with the exception set. */
static inline int bk_status(bk_args *a, int64_t rc, PyObject *range_exc, const char *range_msg)
{
    bk_release(a);
    if (rc >= 0)
        return 0;
    if (rc == BK_OUT_OF_RANGE && range_exc != NULL)
        PyErr_SetString(range_exc, range_msg);
    else
        PyErr_NoMemory();
    return -1;
}

/* The end of a call that returns None and whose kernel can only run out of memory. */
static inline PyObject *bk_done(bk_args *a, int rc)
{
    if (bk_status(a, rc, NULL, NULL) != 0)
        return NULL;
    Py_RETURN_NONE;
}

/* Sort key[s0:s1] ascending, carrying a and b along, keeping ties in order:
 * insertion sort for the usual handful of entries, bottom-up merge sort above 32.
 * Returns 0, or -1 when scratch memory could not be allocated. */
static inline int bk_stable_sort3(int64_t *key, int64_t *a, int64_t *b, int64_t s0, int64_t s1)
{
    int64_t n = s1 - s0;
    if (n <= 32) {
        for (int64_t i = s0 + 1; i < s1; i++) {
            int64_t k = key[i], x = a[i], y = b[i];
            int64_t j = i - 1;
            while (j >= s0 && key[j] > k) {
                key[j + 1] = key[j];
                a[j + 1] = a[j];
                b[j + 1] = b[j];
                j--;
            }
            key[j + 1] = k;
            a[j + 1] = x;
            b[j + 1] = y;
        }
        return 0;
    }
    int64_t *mem = (int64_t *)malloc((size_t)(6 * n) * sizeof(int64_t));
    if (mem == NULL)
        return -1;
    int64_t *ks = mem, *as = mem + n, *bs = mem + 2 * n;
    int64_t *kt = mem + 3 * n, *at = mem + 4 * n, *bt = mem + 5 * n;
    memcpy(ks, key + s0, (size_t)n * sizeof(int64_t));
    memcpy(as, a + s0, (size_t)n * sizeof(int64_t));
    memcpy(bs, b + s0, (size_t)n * sizeof(int64_t));
    for (int64_t width = 1; width < n; width *= 2) {
        for (int64_t lo = 0; lo < n; lo += 2 * width) {
            int64_t mid = lo + width < n ? lo + width : n;
            int64_t hi = lo + 2 * width < n ? lo + 2 * width : n;
            int64_t i = lo, j = mid, o = lo;
            while (i < mid && j < hi) {
                if (ks[j] < ks[i]) {
                    kt[o] = ks[j]; at[o] = as[j]; bt[o] = bs[j]; j++;
                } else {
                    kt[o] = ks[i]; at[o] = as[i]; bt[o] = bs[i]; i++;
                }
                o++;
            }
            while (i < mid) { kt[o] = ks[i]; at[o] = as[i]; bt[o] = bs[i]; i++; o++; }
            while (j < hi) { kt[o] = ks[j]; at[o] = as[j]; bt[o] = bs[j]; j++; o++; }
        }
        int64_t *t;
        t = ks; ks = kt; kt = t;
        t = as; as = at; at = t;
        t = bs; bs = bt; bt = t;
    }
    memcpy(key + s0, ks, (size_t)n * sizeof(int64_t));
    memcpy(a + s0, as, (size_t)n * sizeof(int64_t));
    memcpy(b + s0, bs, (size_t)n * sizeof(int64_t));
    free(mem);
    return 0;
}

/* ------------------------------------------------------------------ threads
 *
 * bk_parallel_for runs fn(ctx, task, worker) for every task in [0, n_tasks) on
 * n_workers threads (the caller's thread is worker 0), handing tasks out in
 * order from a shared counter. Threads are started for the call and joined
 * before it returns: nothing persists between calls, so a process that forks
 * (multiprocessing's default on Linux) can use the kernels in the child, which
 * an OpenMP runtime's thread pool does not allow. Kernels split their work into
 * a fixed number of tasks that does not depend on the worker count, so results
 * never depend on it. A task returns 0, or nonzero on failure (e.g. no memory):
 * then no further tasks start and bk_parallel_for returns that value.
 */
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <unistd.h>
#ifdef __linux__
#include <sched.h>
#endif

#define BK_MAX_WORKERS 64

typedef int (*bk_task_fn)(void *ctx, int64_t task, int worker);

/* Workers to use for n_tasks tasks: the CPUs this process may run on, or the
 * BUMPKIT_THREADS environment variable, and never more than the tasks. */
static inline int bk_workers(int64_t n_tasks)
{
    long n = 0;
    const char *env = getenv("BUMPKIT_THREADS");
    if (env != NULL && *env != '\0')
        n = strtol(env, NULL, 10);
    if (n <= 0) {
#if defined(__linux__) && defined(CPU_COUNT)
        cpu_set_t set;
        if (sched_getaffinity(0, sizeof(set), &set) == 0)
            n = CPU_COUNT(&set);
#endif
        if (n <= 0)
            n = sysconf(_SC_NPROCESSORS_ONLN);
    }
    if (n < 1)
        n = 1;
    if (n > BK_MAX_WORKERS)
        n = BK_MAX_WORKERS;
    if (n_tasks < n)
        n = n_tasks < 1 ? 1 : (long)n_tasks;
    return (int)n;
}

typedef struct {
    bk_task_fn fn;
    void *ctx;
    int64_t n_tasks;
    atomic_llong next;
    atomic_int status;
} bk_pool;

typedef struct {
    bk_pool *pool;
    int worker;
} bk_worker_arg;

static inline void bk_work(bk_pool *pool, int worker)
{
    for (;;) {
        if (atomic_load_explicit(&pool->status, memory_order_relaxed) != 0)
            return;
        int64_t t = (int64_t)atomic_fetch_add(&pool->next, 1);
        if (t >= pool->n_tasks)
            return;
        int rc = pool->fn(pool->ctx, t, worker);
        if (rc != 0) {
            int zero = 0;
            atomic_compare_exchange_strong(&pool->status, &zero, rc);
        }
    }
}

static void *bk_worker_main(void *arg)
{
    bk_worker_arg *w = (bk_worker_arg *)arg;
    bk_work(w->pool, w->worker);
    return NULL;
}

static inline int bk_parallel_for(int64_t n_tasks, int n_workers, bk_task_fn fn, void *ctx)
{
    bk_pool pool;
    pool.fn = fn;
    pool.ctx = ctx;
    pool.n_tasks = n_tasks;
    atomic_init(&pool.next, 0);
    atomic_init(&pool.status, 0);
    if (n_workers > BK_MAX_WORKERS)
        n_workers = BK_MAX_WORKERS;
    pthread_t threads[BK_MAX_WORKERS];
    bk_worker_arg args[BK_MAX_WORKERS];
    int started = 0;
    for (int w = 1; w < n_workers && w < n_tasks; w++) {
        args[w].pool = &pool;
        args[w].worker = w;
        if (pthread_create(&threads[w], NULL, bk_worker_main, &args[w]) != 0)
            break; /* fewer threads: the started ones and this one do all the tasks */
        started = w;
    }
    bk_work(&pool, 0);
    for (int w = 1; w <= started; w++)
        pthread_join(threads[w], NULL);
    return atomic_load(&pool.status);
}

#endif

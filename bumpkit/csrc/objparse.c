/* Kernels of the fast OBJ reader (see bumpkit/io/objparse.py and obj.py).
 *
 * parse_obj runs in two calls: count() splits the file into pieces just after a
 * newline and counts the elements of each piece in parallel (bk_parallel_for,
 * one piece per task), giving the element counts before every piece; the
 * wrapper allocates the arrays and parse() fills them, again one piece per
 * task. The pieces are the caller's n_chunks, never derived from the worker
 * count, and each piece only writes its own rows and its own entry of the
 * per-piece results (combined in piece order afterwards), so the result never
 * depends on the thread count. index_vertices is one serial pass.
 *
 * Every loop advances or stops; integers and exponents read from the file
 * saturate instead of wrapping (a huge index is out of range, a huge exponent
 * gives 0 or inf, as Python reads them).
 */
#include "bk.h"
#include <locale.h>
#include <math.h>
#include <sys/random.h>
#include <time.h>

#define IS_BLANK(ch) ((ch) == 32 || (ch) == 9 || (ch) == 11 || (ch) == 12) /* as Python splits */
#define IS_DIGIT(ch) ((ch) >= 48 && (ch) <= 57)

/* 10.0 ** e for an integer e, computed by squaring with a libm fallback for
 * |e| > 65536: every intermediate is exact for |e| <= 22. */
static double pow10_int(int64_t e)
{
    double r = 1.0, a = 10.0;
    int invert = e < 0;
    uint64_t x = invert ? (uint64_t)0 - (uint64_t)e : (uint64_t)e;
    if (x > 0x10000)
        return pow(10.0, (double)e);
    while (x != 0) {
        if (x & 1)
            r *= a;
        x >>= 1;
        a *= a;
    }
    return invert ? 1.0 / r : r;
}

/* Numbers longer than this are left to trimesh (a correctly rounded parse of any
 * length is Python's job); no real file has them. */
#define MAX_NUMBER_BYTES 400

/* ends a number: the end of the buffer, a blank, a line end or a comment */
static inline int ends_token(const uint8_t *buf, int64_t i, int64_t n)
{
    return i >= n || IS_BLANK(buf[i]) || buf[i] == 10 || buf[i] == 13 || buf[i] == 35;
}

/* case-insensitive: does buf[i:j] spell word? */
static int spells(const uint8_t *buf, int64_t i, int64_t j, const char *word)
{
    size_t len = strlen(word);
    if ((size_t)(j - i) != len)
        return 0;
    for (size_t q = 0; q < len; q++)
        if ((buf[i + (int64_t)q] | 32) != (uint8_t)word[q])
            return 0;
    return 1;
}

/* buf[i:j] (a decimal number the scanner accepted) as the correctly rounded
 * double, as Python's float() reads it; locale-independent. */
static double strtod_c(const uint8_t *buf, int64_t i, int64_t j)
{
    static locale_t c_locale = (locale_t)0;
    if (c_locale == (locale_t)0) { /* a benign race: every thread makes an equal one */
        locale_t made = newlocale(LC_ALL_MASK, "C", (locale_t)0);
        if (made != (locale_t)0 && !__sync_bool_compare_and_swap(&c_locale, (locale_t)0, made))
            freelocale(made);
    }
    char text[MAX_NUMBER_BYTES + 1];
    memcpy(text, buf + i, (size_t)(j - i));
    text[j - i] = 0;
    return c_locale != (locale_t)0 ? strtod_l(text, NULL, c_locale) : strtod(text, NULL);
}

/* Parse one number from buf[*pi:n] (leading blanks skipped), with Python's
 * float() grammar less its underscores: [+-] digits [. digits] [e [+-] digits]
 * (digits on at least one side of the point), or nan / inf / infinity in any
 * case, followed by a blank, a line end or a comment. Returns 1 and the value,
 * or 0 when no such number is there (the line is then left to trimesh); *pi
 * moves past what was read. The value is the correctly rounded double: up to 15
 * significant digits and a power of ten up to 22 are one exact operation (the
 * common case), anything else goes through strtod. */
static int parse_float(const uint8_t *buf, int64_t *pi, int64_t n, double *out)
{
    int64_t i = *pi;
    while (i < n && IS_BLANK(buf[i]))
        i++;
    const int64_t begin = i;
    int neg = 0;
    if (i < n && (buf[i] == 45 || buf[i] == 43)) {
        neg = buf[i] == 45;
        i++;
    }
    if (i < n && ((buf[i] | 32) == 110 || (buf[i] | 32) == 105)) {
        int64_t j = i;
        while (!ends_token(buf, j, n))
            j++;
        *pi = j;
        if (spells(buf, i, j, "nan"))
            *out = neg ? -(double)NAN : (double)NAN;
        else if (spells(buf, i, j, "inf") || spells(buf, i, j, "infinity"))
            *out = neg ? -(double)INFINITY : (double)INFINITY;
        else
            return 0;
        return 1;
    }
    int64_t mant = 0, exp10 = 0;
    int ndig = 0, seen = 0;
    while (i < n && IS_DIGIT(buf[i])) {
        seen = 1;
        if (ndig < 18) {
            mant = mant * 10 + (buf[i] - 48);
            ndig += mant > 0 ? 1 : 0;
        } else {
            exp10 += 1;
        }
        i++;
    }
    if (i < n && buf[i] == 46) {
        i++;
        while (i < n && IS_DIGIT(buf[i])) {
            seen = 1;
            if (ndig < 18) {
                mant = mant * 10 + (buf[i] - 48);
                ndig += mant > 0 ? 1 : 0;
                exp10 -= 1;
            }
            i++;
        }
    }
    if (!seen) {
        *pi = i;
        return 0;
    }
    if (i < n && (buf[i] | 32) == 101) {
        i++;
        int eneg = 0;
        if (i < n && (buf[i] == 45 || buf[i] == 43)) {
            eneg = buf[i] == 45;
            i++;
        }
        int64_t e = 0;
        int eseen = 0;
        while (i < n && IS_DIGIT(buf[i])) {
            if (e < 1000000000) /* saturates: beyond it every value is 0 or inf */
                e = e * 10 + (buf[i] - 48);
            eseen = 1;
            i++;
        }
        if (!eseen) {
            *pi = i;
            return 0;
        }
        exp10 += eneg ? -e : e;
    }
    *pi = i;
    if (!ends_token(buf, i, n) || i - begin > MAX_NUMBER_BYTES)
        return 0;
    if (ndig > 15 || exp10 > 22 || exp10 < -22) {
        *out = strtod_c(buf, begin, i);
        return 1;
    }
    double val = (double)mant; /* exact: < 10^15 */
    if (exp10 < 0)
        val = val / pow10_int(-exp10);
    else if (exp10 > 0)
        val = val * pow10_int(exp10);
    *out = neg ? -val : val;
    return 1;
}

/* k floats of one v / vt / vn line into dst[0..k), each rounded to float;
 * 0 where a value does not parse */
static int parse_row(const uint8_t *buf, int64_t *pi, int64_t n, float *dst, int k)
{
    double val;
    for (int j = 0; j < k; j++) {
        if (!parse_float(buf, pi, n, &val))
            return 0;
        dst[j] = (float)val;
    }
    return 1;
}

/* Parse an optionally negative integer; returns whether a digit was seen. */
static int parse_int(const uint8_t *buf, int64_t *pi, int64_t n, int64_t *out)
{
    int64_t i = *pi;
    int neg = 0;
    if (i < n && buf[i] == 45) {
        neg = 1;
        i++;
    }
    int64_t v = 0;
    int seen = 0;
    while (i < n && IS_DIGIT(buf[i])) {
        if (v < ((int64_t)1 << 59)) /* saturates: any larger index is out of range */
            v = v * 10 + (buf[i] - 48);
        seen = 1;
        i++;
    }
    *out = neg ? -v : v;
    *pi = i;
    return seen;
}

/* 0-based index of a 1-based OBJ index; negative ones count back from `count`. */
static inline int64_t obj_index(int64_t a, int64_t count)
{
    return a > 0 ? a - 1 : (int64_t)((uint64_t)count + (uint64_t)a);
}

typedef struct {
    int64_t v, t, n, tri; /* elements (triangles) before / after a piece */
} elem_counts;

/* Counts of v, vt, vn lines and triangles in buf[i:n], counted the way
 * parse_range reads them, and the first face's format (2 has_t + has_n, -1
 * without faces). */
static void count_range(const uint8_t *buf, int64_t i, int64_t n, elem_counts *cnt, int64_t *fmt_out)
{
    int64_t nv = 0, nt = 0, nn = 0, ntri = 0, fmt = -1;
    while (i < n) {
        while (i < n && IS_BLANK(buf[i]))
            i++;
        if (i >= n)
            break;
        uint8_t c = buf[i];
        uint8_t c1 = i + 1 < n ? buf[i + 1] : 10;
        if (c == 118 && IS_BLANK(c1)) {
            nv++;
        } else if (c == 118 && c1 == 116) {
            nt++;
        } else if (c == 118 && c1 == 110) {
            nn++;
        } else if (c == 102 && IS_BLANK(c1)) {
            i++;
            int64_t k = 0;
            for (;;) { /* corner tokens up to the end of the line or a comment */
                while (i < n && IS_BLANK(buf[i]))
                    i++;
                if (i >= n || buf[i] == 10 || buf[i] == 13 || buf[i] == 35)
                    break;
                if (fmt < 0) {
                    int64_t j = i, dummy;
                    int ft = 0, fn = 0;
                    parse_int(buf, &j, n, &dummy);
                    if (j < n && buf[j] == 47) {
                        j++;
                        if (j < n && buf[j] != 47) {
                            ft = 1;
                            parse_int(buf, &j, n, &dummy);
                        }
                        if (j < n && buf[j] == 47)
                            fn = 1;
                    }
                    fmt = 2 * ft + fn;
                }
                k++;
                /* a corner is at least one byte (a control byte too, which the
                 * parse pass refuses): the loop always advances */
                i++;
                while (i < n && buf[i] > 32 && buf[i] != 35)
                    i++;
            }
            ntri += k - 2 > 0 ? k - 2 : 0;
        }
        while (i < n && buf[i] != 10)
            i++;
        i++;
    }
    cnt->v = nv;
    cnt->t = nt;
    cnt->n = nn;
    cnt->tri = ntri;
    *fmt_out = fmt;
}

typedef struct {
    float *pos, *col, *tex, *nrm;
    int64_t *tri_v, *tri_t, *tri_n;
} obj_out;

/* ST_DEFERRED: a statement left to trimesh (materials, lines, ...), but every
 * element and face was still read and checked */
enum { ST_OK = 0, ST_FALLBACK = 1, ST_BAD_INDEX = 2, ST_OVERFLOW = 3, ST_ZERO_INDEX = 4, ST_DEFERRED = 5 };

/* One v / vt / vn line: skip its keyword, parse k floats into row *count of dst
 * and count it. ST_OVERFLOW when the lim rows reserved are full, ST_FALLBACK when
 * a value does not parse. */
static int parse_element(const uint8_t *buf, int64_t *pi, int64_t n, int skip, float *dst, int k,
                         int64_t *count, int64_t lim)
{
    if (*count >= lim)
        return ST_OVERFLOW;
    *pi += skip;
    if (!parse_row(buf, pi, n, dst + k * *count, k))
        return ST_FALLBACK;
    (*count)++;
    return ST_OK;
}

/* Parse the lines in buf[i:n] into the rows from `at` on, at most up to `lim`.
 * Face indices become 0-based (-1 = absent); relative indices and the range
 * check use the element counts so far, so a piece started with the counts of
 * the pieces before it reads exactly as a serial pass would. has_t/has_n: the
 * face format of the file's first face (-1: take it from the first face seen).
 * Returns the status (0 ok, 1 a feature left to trimesh, 2 an index out of
 * range, 3 more elements than reserved, 4 an index 0, 5 a statement left to
 * trimesh with the rest read); *at and *ncol_out: where it stopped. */
static int parse_range(const uint8_t *buf, int64_t i, int64_t n, elem_counts *at, const elem_counts *lim,
                       int64_t has_t, int64_t has_n, const obj_out *o, int64_t *ncol_out)
{
    int64_t iv = at->v, it = at->t, inn = at->n, itri = at->tri;
    int64_t ncol = 0;
    int64_t cv[64], ct[64], cn[64];
    int status = ST_OK, deferred = 0;
    while (i < n) {
        while (i < n && IS_BLANK(buf[i]))
            i++;
        if (i >= n)
            break;
        uint8_t c = buf[i];
        uint8_t c1 = i + 1 < n ? buf[i + 1] : 10;
        if (c == 118 && IS_BLANK(c1)) {
            if ((status = parse_element(buf, &i, n, 1, o->pos, 3, &iv, lim->v)) != ST_OK)
                goto done;
            /* optional r g b, in the colour row of the vertex just read */
            int64_t j = i;
            while (j < n && IS_BLANK(buf[j]))
                j++;
            if (j < n && buf[j] != 10 && buf[j] != 13 && buf[j] != 35) {
                if (!parse_row(buf, &i, n, o->col + 3 * (iv - 1), 3)) {
                    status = ST_FALLBACK;
                    goto done;
                }
                ncol++;
            }
        } else if (c == 118 && c1 == 116) {
            if ((status = parse_element(buf, &i, n, 2, o->tex, 2, &it, lim->t)) != ST_OK)
                goto done;
        } else if (c == 118 && c1 == 110) {
            if ((status = parse_element(buf, &i, n, 2, o->nrm, 3, &inn, lim->n)) != ST_OK)
                goto done;
        } else if (c == 102 && IS_BLANK(c1)) {
            i += 1;
            int k = 0;
            for (;;) {
                while (i < n && IS_BLANK(buf[i]))
                    i++;
                if (i >= n || buf[i] == 10 || buf[i] == 13 || buf[i] == 35)
                    break;
                if (k >= 64) {
                    status = ST_FALLBACK;
                    goto done;
                }
                int64_t a, b = 0, cc = 0;
                int ft = 0, fn = 0;
                if (!parse_int(buf, &i, n, &a)) {
                    status = ST_FALLBACK;
                    goto done;
                }
                if (i < n && buf[i] == 47) {
                    i++;
                    if (i < n && buf[i] != 47) {
                        if (!parse_int(buf, &i, n, &b)) {
                            status = ST_FALLBACK;
                            goto done;
                        }
                        ft = 1;
                    }
                    if (i < n && buf[i] == 47) {
                        i++;
                        if (!parse_int(buf, &i, n, &cc)) {
                            status = ST_FALLBACK;
                            goto done;
                        }
                        fn = 1;
                    }
                }
                if (i < n && buf[i] > 32) {
                    status = ST_FALLBACK;
                    goto done;
                }
                if (a == 0 || (ft && b == 0) || (fn && cc == 0)) {
                    status = ST_ZERO_INDEX; /* OBJ counts from 1 (or back from -1) */
                    goto done;
                }
                if (has_t < 0) {
                    has_t = ft;
                    has_n = fn;
                } else if (ft != has_t || fn != has_n) {
                    status = ST_FALLBACK; /* mixed face formats */
                    goto done;
                }
                a = obj_index(a, iv);
                b = ft ? obj_index(b, it) : -1;
                cc = fn ? obj_index(cc, inn) : -1;
                if (a < 0 || a >= iv || (ft && (b < 0 || b >= it)) || (fn && (cc < 0 || cc >= inn))) {
                    status = ST_BAD_INDEX;
                    goto done;
                }
                cv[k] = a;
                ct[k] = b;
                cn[k] = cc;
                k++;
            }
            if (k < 3) {
                status = ST_FALLBACK;
                goto done;
            }
            if (itri + k - 2 > lim->tri) {
                status = ST_OVERFLOW;
                goto done;
            }
            for (int m = 1; m < k - 1; m++) { /* fan, as trimesh triangulates */
                int64_t *tv = o->tri_v + 3 * itri, *tt = o->tri_t + 3 * itri, *tn = o->tri_n + 3 * itri;
                tv[0] = cv[0];
                tv[1] = cv[m];
                tv[2] = cv[m + 1];
                tt[0] = ct[0];
                tt[1] = ct[m];
                tt[2] = ct[m + 1];
                tn[0] = cn[0];
                tn[1] = cn[m];
                tn[2] = cn[m + 1];
                itri++;
            }
        } else if (!(c == 35 || c == 10 || c == 13 || c == 111 || c == 103 || c == 115)) {
            deferred = 1; /* mtllib/usemtl/l/p/curves...: trimesh's job, faces still checked */
        }
        while (i < n && buf[i] != 10)
            i++;
        i++;
    }
done:
    if (status == ST_OK && deferred)
        status = ST_DEFERRED;
    at->v = iv;
    at->t = it;
    at->n = inn;
    at->tri = itri;
    *ncol_out = ncol;
    return status;
}

typedef struct {
    const uint8_t *buf;
    const int64_t *starts;
    elem_counts *cnt;
    int64_t *fmt;
} count_pass;

/* the counting pass over piece c */
static int count_task(void *ctx, int64_t c, int worker)
{
    (void)worker;
    const count_pass *P = (const count_pass *)ctx;
    count_range(P->buf, P->starts[c], P->starts[c + 1], &P->cnt[c], &P->fmt[c]);
    return 0;
}

/* The counting pass: nc pieces split just after a newline (starts, nc + 1), the
 * element counts before every piece (off, 4 (nc + 1)), the corner format of the
 * first face (has_t, has_n; -1 without faces). Returns 0, or -1 out of memory. */
static int count_pieces(const uint8_t *buf, int64_t n, int64_t nc, int64_t *starts, int64_t *off,
                        int64_t *has_t, int64_t *has_n)
{
    elem_counts *cnt = (elem_counts *)malloc((size_t)nc * sizeof(elem_counts));
    int64_t *fmt = (int64_t *)malloc((size_t)nc * sizeof(int64_t));
    if (cnt == NULL || fmt == NULL) {
        free(cnt);
        free(fmt);
        return -1;
    }
    *has_t = *has_n = -1;
    starts[0] = 0;
    starts[nc] = n;
    for (int64_t c = 1; c < nc; c++) { /* piece boundaries just after a newline */
        int64_t p = n * c / nc;
        if (p < starts[c - 1])
            p = starts[c - 1];
        if (p < 1)
            p = 1;
        while (p < n && buf[p - 1] != 10)
            p++;
        starts[c] = p;
    }
    count_pass P = {buf, starts, cnt, fmt};
    bk_parallel_for(nc, nc > 1 ? bk_workers(nc) : 1, count_task, &P);
    for (int64_t c = 0; c < nc; c++) {
        if (fmt[c] >= 0) {
            *has_t = fmt[c] / 2;
            *has_n = fmt[c] % 2;
            break;
        }
    }
    memset(off, 0, 4 * sizeof(int64_t));
    for (int64_t c = 0; c < nc; c++) {
        off[4 * (c + 1) + 0] = off[4 * c + 0] + cnt[c].v;
        off[4 * (c + 1) + 1] = off[4 * c + 1] + cnt[c].t;
        off[4 * (c + 1) + 2] = off[4 * c + 2] + cnt[c].n;
        off[4 * (c + 1) + 3] = off[4 * c + 3] + cnt[c].tri;
    }
    free(cnt);
    free(fmt);
    return 0;
}

typedef struct {
    const uint8_t *buf;
    const int64_t *starts, *off;
    int64_t has_t, has_n;
    const obj_out *o;
    int64_t *res; /* (status, n_colour) per piece */
} parse_pass;

/* the parse of piece c into its rows, from the counts before it */
static int parse_task(void *ctx, int64_t c, int worker)
{
    (void)worker;
    const parse_pass *P = (const parse_pass *)ctx;
    const int64_t *b = P->off + 4 * c, *e = P->off + 4 * (c + 1);
    elem_counts at = {b[0], b[1], b[2], b[3]};
    elem_counts lim = {e[0], e[1], e[2], e[3]};
    int64_t ncol;
    int st = parse_range(P->buf, P->starts[c], P->starts[c + 1], &at, &lim, P->has_t, P->has_n, P->o, &ncol);
    if (st == ST_OK && (at.v != lim.v || at.t != lim.t || at.n != lim.n || at.tri != lim.tri))
        st = ST_FALLBACK; /* the two passes disagree: leave the file to trimesh */
    P->res[2 * c] = st;
    P->res[2 * c + 1] = ncol;
    return 0;
}

/* The parse pass over the counted pieces into o; the status is the first problem
 * in file order (3, the passes disagree, reads as 1), else 1 when a statement was
 * left to trimesh (5). Returns 0, or -1 out of memory. */
static int parse_pieces(const uint8_t *buf, int64_t nc, const int64_t *starts, const int64_t *off,
                        int64_t has_t, int64_t has_n, const obj_out *o, int64_t *status,
                        int64_t *n_colour)
{
    int64_t *res = (int64_t *)malloc((size_t)nc * 2 * sizeof(int64_t));
    if (res == NULL)
        return -1;
    parse_pass P = {buf, starts, off, has_t, has_n, o, res};
    bk_parallel_for(nc, nc > 1 ? bk_workers(nc) : 1, parse_task, &P);
    *status = 0;
    *n_colour = 0;
    int64_t deferred = 0;
    for (int64_t c = 0; c < nc; c++) {
        *n_colour += res[2 * c + 1];
        deferred |= res[2 * c] == ST_DEFERRED;
        if (*status == 0 && res[2 * c] != ST_DEFERRED)
            *status = res[2 * c] == ST_OVERFLOW ? ST_FALLBACK : res[2 * c];
    }
    if (*status == 0 && deferred)
        *status = ST_FALLBACK;
    free(res);
    return 0;
}

/* obj_parse(buf, *, n_chunks=1) -> (status, n_colour, (pos, col, tex, nrm, tri_v, tri_t, tri_n))
 *
 * The whole parse in one call: count the pieces, size the arrays exactly, parse the
 * pieces into their rows. The arrays come back as bytearrays (float32 rows of 3, 3,
 * 2, 3; int64 rows of 3) for the wrapper to view with numpy. */
static PyObject *py_obj_parse(PyObject *self, PyObject *args, PyObject *kwargs)
{
    static char *kwlist[] = {"buf", "n_chunks", NULL};
    PyObject *o_buf;
    Py_ssize_t n_chunks = 1;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "O|$n", kwlist, &o_buf, &n_chunks))
        return NULL;
    if (n_chunks < 1) {
        PyErr_SetString(PyExc_ValueError, "obj_parse: n_chunks must be at least 1");
        return NULL;
    }
    bk_args a = {.n = 0};
    Py_ssize_t s[1];
    const uint8_t *buf = bk_array(&a, o_buf, BK_U8, 0, "buf", 1, BK_SHAPE(BK_ANY), s);
    if (buf == NULL) {
        bk_release(&a);
        return NULL;
    }
    const int64_t n = s[0];
    const int64_t nc = n < 1 ? 1 : (n_chunks < n ? n_chunks : n); /* every piece has a first byte */
    int64_t *starts = (int64_t *)malloc((size_t)(nc + 1) * sizeof(int64_t));
    int64_t *off = (int64_t *)malloc((size_t)(nc + 1) * 4 * sizeof(int64_t));
    int64_t has_t = -1, has_n = -1, status = 0, n_colour = 0;
    int rc = starts && off ? 0 : -1;
    if (rc == 0) {
        Py_BEGIN_ALLOW_THREADS
        rc = count_pieces(buf, n, nc, starts, off, &has_t, &has_n);
        Py_END_ALLOW_THREADS
    }
    /* the arrays, sized by the counts */
    PyObject *arrays[7] = {NULL};
    if (rc == 0) {
        const int64_t *tot = off + 4 * nc;
        const int64_t bytes[7] = {12 * tot[0], 12 * tot[0], 8 * tot[1], 12 * tot[2],
                                  24 * tot[3], 24 * tot[3], 24 * tot[3]};
        for (int i = 0; i < 7 && rc == 0; i++)
            if ((arrays[i] = PyByteArray_FromStringAndSize(NULL, (Py_ssize_t)bytes[i])) == NULL)
                rc = -3; /* the exception is set */
            else
                bk_hint_huge(PyByteArray_AS_STRING(arrays[i]), (size_t)bytes[i]);
    }
    if (rc == 0) {
        obj_out o = {.pos = (float *)PyByteArray_AS_STRING(arrays[0]),
                     .col = (float *)PyByteArray_AS_STRING(arrays[1]),
                     .tex = (float *)PyByteArray_AS_STRING(arrays[2]),
                     .nrm = (float *)PyByteArray_AS_STRING(arrays[3]),
                     .tri_v = (int64_t *)PyByteArray_AS_STRING(arrays[4]),
                     .tri_t = (int64_t *)PyByteArray_AS_STRING(arrays[5]),
                     .tri_n = (int64_t *)PyByteArray_AS_STRING(arrays[6])};
        Py_BEGIN_ALLOW_THREADS
        rc = parse_pieces(buf, nc, starts, off, has_t, has_n, &o, &status, &n_colour);
        Py_END_ALLOW_THREADS
    }
    free(starts);
    free(off);
    bk_release(&a);
    PyObject *result = NULL;
    if (rc == 0)
        result = Py_BuildValue("LL(OOOOOOO)", (long long)status, (long long)n_colour, arrays[0],
                               arrays[1], arrays[2], arrays[3], arrays[4], arrays[5], arrays[6]);
    else if (rc == -1)
        PyErr_NoMemory();
    for (int i = 0; i < 7; i++)
        Py_XDECREF(arrays[i]);
    return result;
}

/* A seed for the vertex hash that a file cannot know in advance, so no file can
 * be built to make its (v, vt, vn) triples collide; the result never depends on it. */
static uint64_t hash_seed(void)
{
    uint64_t seed = 0;
    if (getrandom(&seed, sizeof seed, GRND_NONBLOCK) != (ssize_t)sizeof seed) {
        struct timespec ts;
        clock_gettime(CLOCK_MONOTONIC, &ts);
        seed = (uint64_t)ts.tv_nsec ^ ((uint64_t)ts.tv_sec << 32) ^ (uint64_t)(uintptr_t)&ts;
    }
    return seed;
}

/* splitmix64's finaliser */
static inline uint64_t mix64(uint64_t x)
{
    x ^= x >> 30;
    x *= 0xBF58476D1CE4E5B9ull;
    x ^= x >> 27;
    x *= 0x94D049BB133111EBull;
    return x ^ (x >> 31);
}

/* Vertices per position kept in its chain; any more go to a hash table. */
#define CHAIN_MAX 8

/* One vertex per distinct (v, vt, vn) triple, numbered by first appearance. The
 * first CHAIN_MAX vertices of each position are a chain from head[v] (a short
 * walk, cache-friendly: every real mesh stays there); a position with more
 * (a file made so that one position has a UV per face) puts the rest in an
 * open-addressing hash table of the triples, so every corner costs O(1)
 * expected and a file cannot make the pass quadratic. Returns k, -1 out of
 * memory, -2 a position index outside [0, nv). */
static int64_t index_vertices(const int64_t *fv, const int64_t *ft, const int64_t *fn, int64_t c, int64_t nv,
                              int32_t *inverse, int64_t *first)
{
    int64_t *head = (int64_t *)malloc((size_t)(nv > 0 ? nv : 1) * sizeof(int64_t));
    int64_t *mem = (int64_t *)malloc((size_t)(c > 0 ? 3 * c : 1) * sizeof(int64_t));
    int32_t *slots = NULL; /* the hash table, made when first needed */
    int64_t cap = 16;
    uint64_t seed = 0, mask = 0;
    if (head == NULL || mem == NULL) {
        free(head);
        free(mem);
        return -1;
    }
    int64_t *nxt = mem, *vt = mem + c, *vn = mem + 2 * c;
    for (int64_t v = 0; v < nv; v++)
        head[v] = -1;
    int64_t k = 0;
    for (int64_t r = 0; r < c; r++) {
        int64_t v = fv[r], t = ft[r], q = fn[r];
        if (v < 0 || v >= nv) {
            k = -2;
            break;
        }
        int64_t e = head[v], last = -1, steps = 0;
        while (e >= 0 && !(vt[e] == t && vn[e] == q)) {
            last = e;
            e = nxt[e];
            steps++;
        }
        if (e < 0 && steps < CHAIN_MAX) {
            e = k++;
            vt[e] = t;
            vn[e] = q;
            nxt[e] = -1;
            first[e] = r;
            if (last < 0)
                head[v] = e;
            else
                nxt[last] = e;
        } else if (e < 0) {
            if (slots == NULL) {
                while (cap < 2 * c)
                    cap *= 2;
                slots = (int32_t *)malloc((size_t)cap * sizeof(int32_t));
                if (slots == NULL) {
                    k = -1;
                    break;
                }
                memset(slots, 0xFF, (size_t)cap * sizeof(int32_t)); /* -1: empty */
                seed = hash_seed();
                mask = (uint64_t)cap - 1;
            }
            uint64_t h = mix64(mix64(mix64(seed ^ (uint64_t)v) ^ (uint64_t)t) ^ (uint64_t)q) & mask;
            for (;;) { /* at most c of 2c slots are used: a free slot ends every probe */
                e = slots[h];
                if (e < 0) {
                    e = k++;
                    vt[e] = t;
                    vn[e] = q;
                    first[e] = r;
                    slots[h] = (int32_t)e;
                    break;
                }
                if (fv[first[e]] == v && vt[e] == t && vn[e] == q)
                    break;
                h = (h + 1) & mask;
            }
        }
        inverse[r] = (int32_t)e;
    }
    free(head);
    free(mem);
    free(slots);
    return k;
}

/* obj_index_vertices(fv, ft, fn, *, n_positions, inverse, first) -> k */
static PyObject *py_index_vertices(PyObject *self, PyObject *args, PyObject *kwargs)
{
    static char *kwlist[] = {"fv", "ft", "fn", "n_positions", "inverse", "first", NULL};
    PyObject *o_fv, *o_ft, *o_fn, *out[2] = {NULL, NULL};
    Py_ssize_t nv = -1;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OOO|$nOO", kwlist, &o_fv, &o_ft, &o_fn, &nv,
                                     &out[0], &out[1]) ||
        !bk_required(out, (const char *const[]){"inverse", "first"}, 2, "obj_index_vertices"))
        return NULL;
    if (nv < 0) {
        PyErr_SetString(PyExc_ValueError, "obj_index_vertices: needs n_positions >= 0");
        return NULL;
    }
    bk_args a = {.n = 0};
    Py_ssize_t s[1] = {0};
    const int64_t *fv = bk_array(&a, o_fv, BK_I64, 0, "fv", 1, BK_SHAPE(BK_ANY), s);
    const Py_ssize_t c = s[0];
    const int64_t *ft = fv ? bk_array(&a, o_ft, BK_I64, 0, "ft", 1, BK_SHAPE(c), NULL) : NULL;
    const int64_t *fn = ft ? bk_array(&a, o_fn, BK_I64, 0, "fn", 1, BK_SHAPE(c), NULL) : NULL;
    int32_t *inverse = fn ? bk_array(&a, out[0], BK_I32, 1, "inverse", 1, BK_SHAPE(c), NULL) : NULL;
    int64_t *first = inverse ? bk_array(&a, out[1], BK_I64, 1, "first", 1, BK_SHAPE(c), NULL) : NULL;
    if (first == NULL) {
        bk_release(&a);
        return NULL;
    }
    int64_t k;
    Py_BEGIN_ALLOW_THREADS
    k = index_vertices(fv, ft, fn, c, nv, inverse, first);
    Py_END_ALLOW_THREADS
    if (bk_status(&a, k, PyExc_IndexError, "position index out of range") != 0)
        return NULL;
    return PyLong_FromLongLong((long long)k);
}

PyMethodDef bk_objparse_methods[] = {
    {"obj_parse", (PyCFunction)(void (*)(void))py_obj_parse, METH_VARARGS | METH_KEYWORDS,
     "obj_parse(buf, *, n_chunks=1) -> (status, n_colour, (pos, col, tex, nrm, tri_v, tri_t, tri_n))"},
    {"obj_index_vertices", (PyCFunction)(void (*)(void))py_index_vertices,
     METH_VARARGS | METH_KEYWORDS,
     "obj_index_vertices(fv, ft, fn, *, n_positions, inverse, first) -> k"},
    {NULL, NULL, 0, NULL}};

/* The reference's corner angle, (float)acos((double)cos) for a float cos in
 * [-1, 1], bit for bit, without calling acos for nearly every cos.
 *
 * acos is evaluated in double as in fdlibm's e_acos.c (asin(x) = x + x R(x^2)
 * with its rational R, the half-angle form 2 asin(sqrt((1 - |x|) / 2)) beyond
 * |x| = 0.5): within a few units of the last double place of the true value, as is
 * the C library's acos. Both then round to the same float unless a float rounding
 * boundary lies within their distance, so the result is taken only when the whole
 * interval d +- d 2^-40 rounds to one float; otherwise (about one cos in 10^5) the
 * C library's acos decides, as in the reference. mikk_corner_angles does the same
 * two lanes at a time (SSE2 double arithmetic rounds each lane as the scalar
 * instructions do, and both paths run the same operations, branch-free);
 * tools/peers/check_corner_angle.c compares it with (float)acos((double)cos) on
 * every float in [-1, 1]. */
#ifndef BUMPKIT_CORNER_ANGLE_H
#define BUMPKIT_CORNER_ANGLE_H

#include <math.h>
#include <stdint.h>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

/* fdlibm's R(z) = (asin(x) - x) / x^3 z, z = x^2, on z in [0, 0.25] */
static inline double mikk_asin_ratio(double z)
{
    const double p = z * (1.66666666666666657415e-01 +
                          z * (-3.25565818622400915405e-01 +
                               z * (2.01212532134862925881e-01 +
                                    z * (-4.00555345006794114027e-02 +
                                         z * (7.91534994289814532176e-04 +
                                              z * 3.47933107596021167570e-05)))));
    const double q = 1.0 + z * (-2.40339491173441421878e+00 +
                                z * (2.02094576023350569471e+00 +
                                     z * (-6.88283971605453293030e-01 +
                                          z * 7.70381505559019352791e-02)));
    return p / q;
}

static inline float mikk_corner_angle(float cs)
{
    const double pi = 3.14159265358979323846, half_pi = 1.57079632679489661923;
    const double x = (double)cs;
    double d;
    if (x >= -0.5 && x <= 0.5) {
        d = half_pi - (x + x * mikk_asin_ratio(x * x));
    } else {
        double z = (1.0 - fabs(x)) * 0.5, s = sqrt(z);
        double a = 2.0 * (s + s * mikk_asin_ratio(z));
        d = x > 0.0 ? a : pi - a;
    }
    const double margin = d * 0x1p-40;
    const float f = (float)d;
    if ((float)(d - margin) == f && (float)(d + margin) == f)
        return f;
    return (float)acos(x);
}

#if defined(__SSE2__)
/* mikk_asin_ratio on two lanes, the same operations in the same order */
static inline __m128d mikk_asin_ratio2(__m128d z)
{
#define MIKK_STEP(c, acc) _mm_add_pd(_mm_set1_pd(c), _mm_mul_pd(z, acc))
    __m128d p = _mm_set1_pd(3.47933107596021167570e-05);
    p = MIKK_STEP(7.91534994289814532176e-04, p);
    p = MIKK_STEP(-4.00555345006794114027e-02, p);
    p = MIKK_STEP(2.01212532134862925881e-01, p);
    p = MIKK_STEP(-3.25565818622400915405e-01, p);
    p = MIKK_STEP(1.66666666666666657415e-01, p);
    p = _mm_mul_pd(z, p);
    __m128d q = _mm_set1_pd(7.70381505559019352791e-02);
    q = MIKK_STEP(-6.88283971605453293030e-01, q);
    q = MIKK_STEP(2.02094576023350569471e+00, q);
    q = MIKK_STEP(-2.40339491173441421878e+00, q);
    q = MIKK_STEP(1.0, q);
#undef MIKK_STEP
    return _mm_div_pd(p, q);
}

static inline __m128d mikk_select2(__m128d mask, __m128d a, __m128d b)
{
    return _mm_or_pd(_mm_and_pd(mask, a), _mm_andnot_pd(mask, b));
}
#endif

/* out[j] = mikk_corner_angle(cs[j]) for j < k */
static inline void mikk_corner_angles(const float *cs, float *out, int64_t k)
{
    int64_t j = 0;
#if defined(__SSE2__)
    const __m128d one = _mm_set1_pd(1.0), half = _mm_set1_pd(0.5), two = _mm_set1_pd(2.0);
    const __m128d pi = _mm_set1_pd(3.14159265358979323846);
    const __m128d half_pi = _mm_set1_pd(1.57079632679489661923);
    for (; j + 2 <= k; j += 2) {
        const __m128d x = _mm_set_pd((double)cs[j + 1], (double)cs[j]);
        const __m128d ax = _mm_andnot_pd(_mm_set1_pd(-0.0), x);
        const __m128d big = _mm_cmpgt_pd(ax, half); /* not -0.5 <= x <= 0.5 */
        const __m128d zb = _mm_mul_pd(_mm_sub_pd(one, ax), half);
        const __m128d z = mikk_select2(big, zb, _mm_mul_pd(x, x));
        const __m128d r = mikk_asin_ratio2(z);
        const __m128d s = _mm_sqrt_pd(zb);
        const __m128d a = _mm_mul_pd(two, _mm_add_pd(s, _mm_mul_pd(s, r)));
        const __m128d d_big = mikk_select2(_mm_cmpgt_pd(x, _mm_setzero_pd()), a, _mm_sub_pd(pi, a));
        const __m128d d_small = _mm_sub_pd(half_pi, _mm_add_pd(x, _mm_mul_pd(x, r)));
        const __m128d d = mikk_select2(big, d_big, d_small);
        const __m128d margin = _mm_mul_pd(d, _mm_set1_pd(0x1p-40));
        const __m128 f = _mm_cvtpd_ps(d);
        const __m128 same = _mm_and_ps(_mm_cmpeq_ps(f, _mm_cvtpd_ps(_mm_sub_pd(d, margin))),
                                       _mm_cmpeq_ps(f, _mm_cvtpd_ps(_mm_add_pd(d, margin))));
        float fv[4];
        _mm_storeu_ps(fv, f);
        const int ok = _mm_movemask_ps(same);
        out[j] = (ok & 1) ? fv[0] : (float)acos((double)cs[j]);
        out[j + 1] = (ok & 2) ? fv[1] : (float)acos((double)cs[j + 1]);
    }
#endif
    for (; j < k; j++)
        out[j] = mikk_corner_angle(cs[j]);
}

#endif

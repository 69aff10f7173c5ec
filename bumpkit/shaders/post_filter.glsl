// 3x3 image filters (the course's "traitement d'images"): one pass reads the nine texels
// of each pixel's neighbourhood (the course's tc_offset[9]) and combines them by FILTER_MODE:
//   FILTER_WEIGHTED  sum of u_weights[i] * sample[i]      blur, sharpen, laplacian
//   FILTER_MAX       max of the nine samples               dilation
//   FILTER_MIN       min of the nine samples               erosion
//   FILTER_GRADIENT  sqrt(gx^2 + gy^2), gx / gy weighted by u_weights / u_weights_y (Sobel, Prewitt)
// The weight tables come from bumpkit.filters (KERNELS, GRADIENT_KERNELS), index 3*(dy+1)+(dx+1)
// with dy counted down the image, so CPU and GPU use the same numbers.
// Borders (EDGE_MODE): 0 wrap, 1 clamp to edge, 2 mirror about the edge texel (d c b | a b c d),
// 3 half-sample reflect (d c b a | a b c d).
// Alpha is coverage, not colour: it is passed through from the centre texel.
// u_clamp: clamp colour to [0, 1] (what storing each pass in an 8-bit image does).

#include "post_fullscreen.glsl"

#if defined FRAGMENT_SHADER

uniform sampler2D u_source;
uniform float u_weights[9];
uniform float u_weights_y[9];
uniform bool u_clamp;

out vec4 f_color;

int edge_index(int i, int n) {
#if EDGE_MODE == 0
    // offsets are +-1, and GLSL leaves % of negative operands undefined
    return i < 0 ? i + n : (i >= n ? i - n : i);
#elif EDGE_MODE == 1
    return clamp(i, 0, n - 1);
#elif EDGE_MODE == 2
    if (n == 1) return 0;
    if (i < 0) return -i;
    if (i >= n) return 2 * n - 2 - i;
    return i;
#else
    if (i < 0) return -i - 1;
    if (i >= n) return 2 * n - 1 - i;
    return i;
#endif
}

void main() {
    ivec2 size = textureSize(u_source, 0);
    ivec2 p = ivec2(gl_FragCoord.xy);
    vec4 centre = texelFetch(u_source, p, 0);
    vec3 acc = vec3(0.0);
    vec3 acc_y = vec3(0.0);
    vec3 lo = centre.rgb;
    vec3 hi = centre.rgb;
    for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
            // texture rows run bottom-up, image rows top-down: image row offset dy is texel row -dy
            ivec2 q = ivec2(edge_index(p.x + dx, size.x), edge_index(p.y - dy, size.y));
            vec3 s = texelFetch(u_source, q, 0).rgb;
            int k = 3 * (dy + 1) + (dx + 1);
            acc += u_weights[k] * s;
            acc_y += u_weights_y[k] * s;
            lo = min(lo, s);
            hi = max(hi, s);
        }
    }
#if FILTER_MODE == 0
    vec3 rgb = acc;
#elif FILTER_MODE == 1
    vec3 rgb = hi;
#elif FILTER_MODE == 2
    vec3 rgb = lo;
#else
    vec3 rgb = sqrt(acc * acc + acc_y * acc_y);
#endif
    if (u_clamp) {
        rgb = clamp(rgb, 0.0, 1.0);
    }
    f_color = vec4(rgb, centre.a);
}

#endif

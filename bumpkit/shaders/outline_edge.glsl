// Edge-filter outlines over the deferred buffer (outline_gbuffer.glsl): the 3x3 filter named by
// EDGE_FILTER (0 Laplacian, 1 Sobel, 2 Prewitt; weights from bumpkit.filters) is applied to the
// normal (as a vector: the length of the response) and to the depth; where the larger response
// exceeds u_threshold the pixel is outline. The nine samples are u_width pixels apart (the caller
// passes half the line width: both sides of an edge respond). Weights come pre-scaled to a unit
// step response. Drawn as a full-screen pass blended over the shaded frame:
// premultiplied colour (outline colour x e, e), e = 1 on an edge, 0 elsewhere.

#include "post_fullscreen.glsl"

#if defined FRAGMENT_SHADER

uniform sampler2D u_gbuffer;
uniform float u_weights[9];
uniform float u_weights_y[9];
uniform int u_width;
uniform float u_threshold;
uniform float u_depth_weight;
uniform vec3 u_outline_color;

out vec4 f_color;

void main() {
    ivec2 size = textureSize(u_gbuffer, 0);
    ivec2 p = ivec2(gl_FragCoord.xy);
    vec4 acc = vec4(0.0);
    vec4 acc_y = vec4(0.0);
    for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
            ivec2 q = clamp(p + ivec2(dx, -dy) * u_width, ivec2(0), size - 1);
            vec4 g = texelFetch(u_gbuffer, q, 0);
            int k = 3 * (dy + 1) + (dx + 1);
            acc += u_weights[k] * g;
            acc_y += u_weights_y[k] * g;
        }
    }
#if EDGE_FILTER == 0
    float normal_edge = length(acc.xyz);
    float depth_edge = abs(acc.w);
#else
    float normal_edge = sqrt(dot(acc.xyz, acc.xyz) + dot(acc_y.xyz, acc_y.xyz));
    float depth_edge = sqrt(acc.w * acc.w + acc_y.w * acc_y.w);
#endif
    float edge = max(normal_edge, u_depth_weight * depth_edge);
    float e = edge > u_threshold ? 1.0 : 0.0;
    f_color = vec4(u_outline_color * e, e);
}

#endif

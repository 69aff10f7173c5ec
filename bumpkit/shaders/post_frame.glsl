// Conversions between a bumpkit frame (linear colour premultiplied by coverage, the pipeline's
// render target) and the displayed image the course's filters work on (sRGB-encoded colour).
//   FRAME_MODE 0  frame -> display: sRGB(rgb / a) with a kept, or, with FLATTEN, the frame as
//                 shown over black, sRGB(rgb), made opaque (3x3 filters need every pixel's colour)
//   FRAME_MODE 1  display -> frame: linear(rgb) * a
// sRGB transfer function: IEC 61966-2-1.

#include "post_fullscreen.glsl"

#if defined FRAGMENT_SHADER

uniform sampler2D u_source;
out vec4 f_color;

vec3 encode_srgb(vec3 c) {
    c = clamp(c, 0.0, 1.0);
    return mix(c * 12.92, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(vec3(0.0031308), c));
}

vec3 decode_srgb(vec3 c) {
    return mix(c / 12.92, pow((c + 0.055) / 1.055, vec3(2.4)), step(vec3(0.04045), c));
}

void main() {
    vec4 c = texelFetch(u_source, ivec2(gl_FragCoord.xy), 0);
#if FRAME_MODE == 0
#if defined FLATTEN
    f_color = vec4(encode_srgb(c.rgb), 1.0);
#else
    float a = clamp(c.a, 0.0, 1.0);
    f_color = vec4(a > 0.0 ? encode_srgb(c.rgb / a) : vec3(0.0), a);
#endif
#else
    f_color = vec4(decode_srgb(clamp(c.rgb, 0.0, 1.0)) * c.a, c.a);
#endif
}

#endif

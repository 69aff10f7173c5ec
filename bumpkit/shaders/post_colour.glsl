// Colour conversions (the course's "color conversion"), constants from bumpkit.colour:
//   COLOUR_MODE 0 gray   = dot(rgb, u_luma)                      (NTSC 0.299, 0.587, 0.114)
//   COLOUR_MODE 1 sepia  = clamp(gray * u_tint, 0, 1)            (tint 1.2, 1.0, 0.8)
//   COLOUR_MODE 2 heat   = thermal ramp at gray                  (stops u_heat_stops, colours u_heat_colours)
// The ramp is evaluated piecewise linearly rather than read from an 8-bit 1D texture so the
// GPU agrees with the CPU to float precision. Alpha passes through.

#include "post_fullscreen.glsl"

#if defined FRAGMENT_SHADER

#define MAX_HEAT_STOPS 16

uniform sampler2D u_source;
uniform vec3 u_luma;
uniform vec3 u_tint;
uniform int u_heat_count;
uniform float u_heat_stops[MAX_HEAT_STOPS];
uniform vec3 u_heat_colours[MAX_HEAT_STOPS];

out vec4 f_color;

vec3 heat_ramp(float s) {
    s = clamp(s, u_heat_stops[0], u_heat_stops[u_heat_count - 1]);
    for (int i = 1; i < u_heat_count; ++i) {
        if (s <= u_heat_stops[i]) {
            float t = (s - u_heat_stops[i - 1]) / (u_heat_stops[i] - u_heat_stops[i - 1]);
            return mix(u_heat_colours[i - 1], u_heat_colours[i], t);
        }
    }
    return u_heat_colours[u_heat_count - 1];
}

void main() {
    vec4 c = texelFetch(u_source, ivec2(gl_FragCoord.xy), 0);
    float gray = dot(c.rgb, u_luma);
#if COLOUR_MODE == 0
    vec3 rgb = vec3(gray);
#elif COLOUR_MODE == 1
    vec3 rgb = clamp(gray * u_tint, 0.0, 1.0);
#else
    vec3 rgb = heat_ramp(gray);
#endif
    f_color = vec4(rgb, c.a);
}

#endif

// Deferred-shading buffer for edge-filter outlines (the course's "deferred shading + filtre de
// contour"): per pixel the view-space unit normal (rgb) and the linear view depth divided by
// u_depth_scale (a), so depth steps are measured in object sizes. Background stays (0, 0, 0, 0).

#include "lib_transform.glsl"

#if defined VERTEX_SHADER

in vec3 in_position;
in vec3 in_normal;

out vec3 v_view_normal;
out float v_depth;

void main() {
    vec4 view_pos = u_view * u_model * vec4(in_position, 1.0);
    v_view_normal = mat3(u_view) * (u_normal_matrix * in_normal);
    v_depth = -view_pos.z;
    gl_Position = u_proj * view_pos;
}

#elif defined FRAGMENT_SHADER

in vec3 v_view_normal;
in float v_depth;

uniform float u_depth_scale;
out vec4 f_gbuffer;

void main() {
    vec3 n = normalize(v_view_normal);
    if (!gl_FrontFacing) {
        n = -n;
    }
    f_gbuffer = vec4(n, v_depth / u_depth_scale);
}

#endif

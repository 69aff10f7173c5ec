// Outlines by the back-face-culling trick (the course's "en manipulant le Backface Culling"):
// draw only the back faces, pushed outwards along their normals and filled with the outline
// colour; the front faces cover them except in a band around the silhouette.
// The push is done in screen space so the band is u_width pixels wide whatever the distance:
// the vertex moves along the screen projection of its normal by u_width pixels. The depth is
// pushed back slightly (u_depth_push, in NDC) so the front faces win every depth tie at the rim,
// whichever order the two passes are drawn in.

#include "lib_transform.glsl"

#if defined VERTEX_SHADER

in vec3 in_position;
in vec3 in_normal;

uniform vec2 u_viewport;    // target size in pixels
uniform float u_width;      // outline width in pixels
uniform float u_depth_push;

void main() {
    vec4 clip = u_proj * u_view * u_model * vec4(in_position, 1.0);
    vec3 n_world = normalize(u_normal_matrix * in_normal);
    vec4 n_clip = u_proj * u_view * vec4(n_world, 0.0);
    vec2 dir_px = n_clip.xy * u_viewport;  // screen direction of the normal (pixels, unnormalised)
    float len = length(dir_px);
    if (len > 1e-12) {
        clip.xy += (dir_px / len) * u_width * 2.0 / u_viewport * clip.w;
    }
    clip.z += u_depth_push * clip.w;
    gl_Position = clip;
}

#elif defined FRAGMENT_SHADER

uniform vec3 u_outline_color;
out vec4 f_color;

void main() {
    f_color = vec4(u_outline_color, 1.0);
}

#endif

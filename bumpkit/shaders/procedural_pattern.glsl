// A mesh coloured by one of the course's procedural textures (PATTERN, see procedural_lib.glsl),
// evaluated per fragment at the interpolated object-space position V (the course's vertex
// shader: V = pos).
//   default  the pattern as the course draws it: unlit, fColor = pattern(V) (a display colour)
//   LINEAR_OUTPUT  write it sRGB-decoded instead, for a target that is encoded to sRGB later
//   LIT      the pattern as (sRGB-decoded) base colour under the standard surface's lighting
//            (ambient + Lambert + Blinn-Phong, lib_lighting.glsl), normal-mapped with HAS_NORMAL_MAP
//            (the normal map samples its own UV set and transform, uv_for in lib_uv.glsl;
//            NEEDS_UV1 brings in TEXCOORD_1 when it uses that set)
//   BAKE     rasterise in texture space: gl_Position from the mesh's UVs, so the fragment at a
//            texel gets the pattern at the surface point that texel maps to; alpha = coverage

#include "procedural_lib.glsl"
#include "lib_normal_map.glsl"
#include "lib_lighting.glsl"
#include "lib_transform.glsl"
#include "lib_uv.glsl"

#if defined VERTEX_SHADER

in vec3 in_position;
#if defined LIT
in vec3 in_normal;
#endif
#if defined BAKE || defined HAS_NORMAL_MAP
in vec2 in_uv0;
#endif
#if defined NEEDS_UV1
in vec2 in_uv1;
#endif
#if defined HAS_NORMAL_MAP
in vec4 in_tangent;
#endif

uniform vec2 u_uv_offset;
uniform vec3 u_pattern_origin;  // the patterns' centre in object space (0 as in the course)

out vec3 V;  // object-space position
out vec3 v_world_pos;
out vec3 v_normal;
out vec2 v_uv0;
out vec2 v_uv1;
out vec4 v_tangent;

void main() {
    V = in_position - u_pattern_origin;
    v_world_pos = (u_model * vec4(in_position, 1.0)).xyz;
#if defined BAKE
    // u_uv_offset shifts one unit UV tile onto the texture (UVs outside [0, 1] wrap, as a
    // repeat sampler reads them)
    gl_Position = vec4((in_uv0 + u_uv_offset) * 2.0 - 1.0, 0.0, 1.0);
#else
    gl_Position = u_proj * u_view * u_model * vec4(in_position, 1.0);
#endif
#if defined LIT
    v_normal = u_normal_matrix * in_normal;
#else
    v_normal = vec3(0.0, 0.0, 1.0);
#endif
#if defined BAKE || defined HAS_NORMAL_MAP
    v_uv0 = in_uv0;
#else
    v_uv0 = vec2(0.0);
#endif
#if defined NEEDS_UV1
    v_uv1 = in_uv1;
#else
    v_uv1 = v_uv0;
#endif
#if defined HAS_NORMAL_MAP
    v_tangent = model_tangent(in_tangent);
#else
    v_tangent = vec4(0.0);
#endif
}

#elif defined FRAGMENT_SHADER

in vec3 V;
in vec3 v_normal;
in vec2 v_uv0;
in vec2 v_uv1;
in vec4 v_tangent;

uniform vec3 u_camera_pos;
uniform float u_gloss;
in vec3 v_world_pos;

out vec4 fColor;

void main() {
    vec3 color = procedural_color(V);
#if defined LIT
    vec3 n = shading_normal(v_normal, v_tangent, uv_for(v_uv0, v_uv1, u_uvs_normal, u_uvt_normal));
    // the standard surface's lighting (lib_lighting.glsl): ambient + Lambert + Blinn-Phong
    vec3 view_dir = normalize(u_camera_pos - v_world_pos);
    color = procedural_srgb_to_linear(color) * irradiance_term(n)
            + specular_term(n, view_dir, u_gloss);
#elif defined LINEAR_OUTPUT
    color = procedural_srgb_to_linear(color);
#endif
    fColor = vec4(color, 1.0);
}

#endif

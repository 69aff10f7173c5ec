// Cel shading (the course's "cel-shading"): ambient + diffuse, no specular, the diffuse term
// read from a 1D ramp texture at s = max(0, L.N):  colour = base * (ambient + ramp(s) * light).
// The ramp is a W x 1 texture (classic smooth ramp, thresholded N-band ramp, or a user's image);
// s maps onto texel centres, (s * (W - 1) + 0.5) / W, so s = 0 and s = 1 read the end texels.
//   HAS_BASE_MAP    base colour texture (sRGB, sampled linear)            TEXCOORD_0
//   HAS_NORMAL_MAP  bump-mapped normal N' from a tangent-space normal map  TEXCOORD_0 + tangents
//   (the TEXCOORD column is the default: each map samples its own set and transform, uv_for in
//   lib_uv.glsl; NEEDS_UV1 brings in TEXCOORD_1 when a map uses it)
//   PATTERN         base colour replaced by one of the course's procedural textures at the object-space
//                   position (procedural_lib.glsl), sRGB-decoded
//   ALPHA_MASK      discard fragments with alpha < u_alpha_cutoff
// Output: linear colour, alpha 1 (coverage).

#include "lib_normal_map.glsl"
#include "procedural_lib.glsl"
#include "lib_transform.glsl"
#include "lib_uv.glsl"

#if defined VERTEX_SHADER

in vec3 in_position;
in vec3 in_normal;
#if defined HAS_BASE_MAP || defined HAS_NORMAL_MAP || defined ALPHA_MASK
in vec2 in_uv0;
#endif
#ifdef NEEDS_UV1
in vec2 in_uv1;
#endif
#ifdef HAS_NORMAL_MAP
in vec4 in_tangent;
#endif

uniform vec3 u_pattern_origin;  // procedural patterns' centre in object space

out vec3 v_object_pos;
out vec3 v_normal;
out vec2 v_uv0;
out vec2 v_uv1;
out vec4 v_tangent;

void main() {
    v_object_pos = in_position - u_pattern_origin;
    v_normal = u_normal_matrix * in_normal;
#if defined HAS_BASE_MAP || defined HAS_NORMAL_MAP || defined ALPHA_MASK
    v_uv0 = in_uv0;
#else
    v_uv0 = vec2(0.0);
#endif
#ifdef NEEDS_UV1
    v_uv1 = in_uv1;
#else
    v_uv1 = v_uv0;
#endif
#ifdef HAS_NORMAL_MAP
    v_tangent = model_tangent(in_tangent);
#else
    v_tangent = vec4(0.0);
#endif
    gl_Position = u_proj * u_view * u_model * vec4(in_position, 1.0);
}

#elif defined FRAGMENT_SHADER

in vec3 v_object_pos;
in vec3 v_normal;
in vec2 v_uv0;
in vec2 v_uv1;
in vec4 v_tangent;

uniform vec3 u_light_dir;
uniform vec3 u_light_color;
uniform vec3 u_ambient;
uniform vec4 u_base_color;
uniform sampler2D u_base_map;
uniform float u_alpha_cutoff;
uniform sampler2D u_ramp;

out vec4 f_color;

void main() {
    vec4 base = u_base_color;
#ifdef HAS_BASE_MAP
    base *= texture(u_base_map, uv_for(v_uv0, v_uv1, u_uvs_base, u_uvt_base));
#endif
#ifdef PATTERN
    base.rgb = procedural_srgb_to_linear(procedural_color(v_object_pos));
#endif
#ifdef ALPHA_MASK
    if (base.a < u_alpha_cutoff) {
        discard;
    }
#endif
    vec3 n = shading_normal(v_normal, v_tangent, uv_for(v_uv0, v_uv1, u_uvs_normal, u_uvt_normal));
    if (!gl_FrontFacing) {
        n = -n;  // seen from behind (open meshes): light the side we see
    }
    float s = max(0.0, dot(u_light_dir, n));
    float w = float(textureSize(u_ramp, 0).x);
    vec3 diffuse = texture(u_ramp, vec2((s * (w - 1.0) + 0.5) / w, 0.5)).rgb;
    f_color = vec4(base.rgb * (u_ambient + diffuse * u_light_color), 1.0);
}

#endif

// The surface pass: base colour lit by the key and fill lights, with the special maps
// switched on by defines (each map is one variant of this program). The TEXCOORD column is
// the default: each map samples its own set and transform (uv_for, lib_uv.glsl; NEEDS_UV1 brings in
// TEXCOORD_1 when a map other than the light map uses it):
//   HAS_BASE_MAP      base colour texture (sRGB, sampled linear)       TEXCOORD_0
//   HAS_NORMAL_MAP    tangent-space normal map (needs in_tangent)      TEXCOORD_0
//   HAS_LIGHTMAP      light map: replaces ambient + diffuse lighting   TEXCOORD_1
//   HAS_GLOSS_MAP     gloss map (red channel): modulates specular     TEXCOORD_0
//   HAS_ALPHA_MAP     alpha map (red channel) instead of base alpha    TEXCOORD_0
//   ALPHA_MASK        discard fragments with alpha < u_alpha_cutoff (glTF MASK)
//   ALPHA_BLEND       output alpha for blending (glTF BLEND)
//   HAS_EMISSIVE_MAP  emissive texture x u_emissive, added after lighting
//   HAS_OCCLUSION_MAP ambient occlusion (red channel): darkens the ambient  TEXCOORD_0
//                     light only (glTF occlusionTexture: indirect light), not over a light map
//   OUTPUT_NORMAL     write the shading normal N' (world space) instead of colour
//   OUTPUT_DIFFUSE    write only max(N'.L, 0) (the term the flat-quad test checks)
//   OUTPUT_UV         write the TEXCOORD_0 the fragment samples (verify locates errors with it)
//   INSTANCED         per-instance model matrices (lib_transform.glsl; bumpkit.render.instancing)
//   LOOK_PBR          the glTF metallic-roughness BRDF under the environment (lib_pbr.glsl)
//                     instead of the key/fill lights: roughness = 1 - gloss x gloss map,
//                     metallic = u_metallic x HAS_METALLIC_MAP's texel, occlusion on all of it
//                     (all the light is indirect), base colour x HAS_VERTEX_COLOR's COLOR_0
// Output is linear colour (rgb) and coverage/opacity (a) in a float target.
// Includes sit at the top level so every stage sees them and #line numbering stays right.

#include "lib_lighting.glsl"
#include "lib_pbr.glsl"
#include "lib_normal_map.glsl"
#include "lib_transform.glsl"
#include "lib_uv.glsl"

#if defined VERTEX_SHADER

in vec3 in_position;
in vec3 in_normal;
in vec2 in_uv0;
#if defined HAS_LIGHTMAP || defined NEEDS_UV1
in vec2 in_uv1;
#endif
#ifdef HAS_NORMAL_MAP
in vec4 in_tangent;
#endif
#ifdef HAS_VERTEX_COLOR
in vec4 in_color;
#endif


out vec4 v_color;
out vec3 v_world_pos;
out vec3 v_normal;
out vec2 v_uv0;
out vec2 v_uv1;
out vec4 v_tangent;

void main() {
    vec4 world = MODEL_MATRIX * vec4(in_position, 1.0);
    v_world_pos = world.xyz;
    v_normal = NORMAL_MATRIX * in_normal;
    v_uv0 = in_uv0;
#ifdef HAS_VERTEX_COLOR
    v_color = in_color;
#else
    v_color = vec4(1.0);
#endif
#if defined HAS_LIGHTMAP || defined NEEDS_UV1
    v_uv1 = in_uv1;
#else
    v_uv1 = in_uv0;
#endif
#ifdef HAS_NORMAL_MAP
    v_tangent = model_tangent(in_tangent);
#else
    v_tangent = vec4(0.0);
#endif
    gl_Position = u_proj * u_view * world;
}

#elif defined FRAGMENT_SHADER

in vec4 v_color;
in vec3 v_world_pos;
in vec3 v_normal;
in vec2 v_uv0;
in vec2 v_uv1;
in vec4 v_tangent;

uniform vec3 u_camera_pos;
uniform vec4 u_base_color;
uniform float u_gloss;
uniform vec3 u_emissive;
uniform float u_alpha_cutoff;
uniform bool u_double_sided;
uniform sampler2D u_base_map;
uniform sampler2D u_lightmap;
uniform sampler2D u_gloss_map;
uniform sampler2D u_alpha_map;
uniform sampler2D u_emissive_map;
uniform sampler2D u_occlusion_map;
uniform float u_occlusion_strength;
uniform sampler2D u_metallic_map;
uniform float u_metallic;

out vec4 f_color;

void main() {
    vec4 base = u_base_color;
#ifdef LOOK_PBR
    base *= v_color;  // glTF COLOR_0 multiplies the base colour
#endif
#ifdef HAS_BASE_MAP
    base *= texture(u_base_map, uv_for(v_uv0, v_uv1, u_uvs_base, u_uvt_base));
#endif
    float alpha = base.a;
#ifdef HAS_ALPHA_MAP
    alpha = u_base_color.a * texture(u_alpha_map, uv_for(v_uv0, v_uv1, u_uvs_alpha, u_uvt_alpha)).r;
#endif
#ifdef ALPHA_MASK
    // glTF MASK: opaque when alpha >= cutoff, else not drawn
    if (alpha < u_alpha_cutoff) {
        discard;
    }
    alpha = 1.0;
#elif !defined ALPHA_BLEND
    alpha = 1.0;
#endif

    vec3 n = shading_normal(v_normal, v_tangent, uv_for(v_uv0, v_uv1, u_uvs_normal, u_uvt_normal));
    if (u_double_sided && !gl_FrontFacing) {
        n = -n;  // glTF doubleSided: back faces are lit with the reversed normal
    }

#if defined OUTPUT_NORMAL
    f_color = vec4(n, 1.0);
#elif defined OUTPUT_UV
    f_color = vec4(v_uv0, 0.0, 1.0);
#elif defined OUTPUT_DIFFUSE
    f_color = vec4(vec3(diffuse_term(n)), 1.0);
#else
    vec3 view_dir = normalize(u_camera_pos - v_world_pos);
    float gloss = u_gloss;
#ifdef HAS_GLOSS_MAP
    gloss *= texture(u_gloss_map, uv_for(v_uv0, v_uv1, u_uvs_gloss, u_uvt_gloss)).r;
#endif
#if defined LOOK_PBR
    float metallic = u_metallic;
#ifdef HAS_METALLIC_MAP
    metallic *= texture(u_metallic_map, uv_for(v_uv0, v_uv1, u_uvs_metallic, u_uvt_metallic)).r;
#endif
    vec3 color = ibl_radiance(n, view_dir, base.rgb, clamp(metallic, 0.0, 1.0), clamp(1.0 - gloss, 0.0, 1.0));
#ifdef HAS_OCCLUSION_MAP
    float ao = texture(u_occlusion_map, uv_for(v_uv0, v_uv1, u_uvs_occlusion, u_uvt_occlusion)).r;
    color *= 1.0 + u_occlusion_strength * (ao - 1.0);  // glTF: on the indirect light, here all of it
#endif
#else
#ifdef HAS_LIGHTMAP
    vec3 irradiance = texture(u_lightmap, v_uv1).rgb;
#else
    vec3 irradiance = irradiance_term(n);
#ifdef HAS_OCCLUSION_MAP
    // glTF: occlusion = 1 + strength * (ao - 1), applied to the ambient (indirect) term
    float ao = texture(u_occlusion_map, uv_for(v_uv0, v_uv1, u_uvs_occlusion, u_uvt_occlusion)).r;
    irradiance -= (1.0 - (1.0 + u_occlusion_strength * (ao - 1.0))) * u_ambient;
#endif
#endif
    vec3 color = base.rgb * irradiance + specular_term(n, view_dir, gloss);
#endif
    vec3 emissive = u_emissive;
#ifdef HAS_EMISSIVE_MAP
    emissive *= texture(u_emissive_map, uv_for(v_uv0, v_uv1, u_uvs_emissive, u_uvt_emissive)).rgb;
#endif
    // emission is light leaving the surface by itself: added after lighting
    f_color = vec4(color + emissive, alpha);
#endif
}

#endif

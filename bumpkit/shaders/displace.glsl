// The displacement pass: vertices moved along the normal by (height - offset) * scale, on
// a mesh made dense enough by tessellation shaders, with the displaced surface's normals
// recomputed from its partial derivatives.
//
// Per patch (an input triangle) the TCS picks tessellation levels from each edge's
// world-space length x u_texels_per_unit / u_texels_per_segment (clamped to
// 1..u_max_tess_level; the CPU splits longer edges first, see bumpkit/render/displace.py): the
// same for both triangles of an edge, UV seams included, so there are no T-junction cracks.
// The TES moves each new vertex to S(u, v) = P + n * s * (h(u, v) - offset). The normal of
// the displaced surface is evaluated per fragment, N_S = normalize(dS/du x dS/dv): within one
// triangle P and n are affine in (u, v), so dP/du, dP/dv (and dn/du, dn/dv) come from the
// course's tangent-space formula on the patch's edges and UV deltas -- no tangent attribute
// is used, so this is independent of the tangents being verified -- and h_u, h_v are central
// differences over one texel (the kernel bumpkit.normalmap uses by default).
// Patches with a degenerate UV triangle have no (u, v) derivatives: they write coverage 0.5
// in OUTPUT_NORMAL mode so verification can leave them out.
// The height map samples TEXCOORD_0 as it is (it comes from flags, not a file's material); the
// base colour and gloss maps sample their own set and transform (uv_for in lib_uv.glsl; with
// NEEDS_UV1 TEXCOORD_1 is carried through the tessellation stages, interpolated as uv0 is).
// INSTANCED (many rigid placements of one mesh in one call, bumpkit.render.instancing): the
// per-instance model and normal matrices are carried from the vertex stage to the evaluation
// and fragment stages; edge lengths, and so the tessellation levels, are the mesh's own.

#include "lib_lighting.glsl"
#include "lib_transform.glsl"
#include "lib_uv.glsl"

uniform sampler2D u_height_map;

#if defined VERTEX_SHADER

in vec3 in_position;
in vec3 in_normal;
in vec2 in_uv0;
in float in_scale;
#ifdef NEEDS_UV1
in vec2 in_uv1;
#endif

out vec3 vc_position;
out vec3 vc_normal;
out vec2 vc_uv;
out vec2 vc_uv1;
out float vc_scale;
#ifdef INSTANCED
out mat4 vc_model;
out mat3 vc_normal_matrix;
#endif

void main() {
    vc_scale = in_scale;
#ifdef INSTANCED
    vc_model = MODEL_MATRIX;
    vc_normal_matrix = NORMAL_MATRIX;
#endif
#ifdef NEEDS_UV1
    vc_uv1 = in_uv1;
#else
    vc_uv1 = in_uv0;
#endif
    vc_position = in_position;
    vc_normal = in_normal;
    vc_uv = in_uv0;
}

#elif defined TESS_CONTROL_SHADER

layout(vertices = 3) out;

in vec3 vc_position[];
in vec3 vc_normal[];
in vec2 vc_uv[];
in vec2 vc_uv1[];
in float vc_scale[];

out vec3 tc_position[];
out vec3 tc_normal[];
out vec2 tc_uv[];
out vec2 tc_uv1[];
out float tc_scale[];
#ifdef INSTANCED
in mat4 vc_model[];
in mat3 vc_normal_matrix[];
out mat4 tc_model[];
out mat3 tc_normal_matrix[];
#endif

uniform float u_texels_per_unit;
uniform float u_texels_per_segment;
uniform float u_max_tess_level;

float edge_level(int a, int b) {
    float texels = distance(vc_position[a], vc_position[b]) * u_texels_per_unit;
    return clamp(ceil(texels / u_texels_per_segment), 1.0, u_max_tess_level);
}

void main() {
    tc_position[gl_InvocationID] = vc_position[gl_InvocationID];
    tc_normal[gl_InvocationID] = vc_normal[gl_InvocationID];
    tc_uv[gl_InvocationID] = vc_uv[gl_InvocationID];
    tc_uv1[gl_InvocationID] = vc_uv1[gl_InvocationID];
    tc_scale[gl_InvocationID] = vc_scale[gl_InvocationID];
#ifdef INSTANCED
    tc_model[gl_InvocationID] = vc_model[gl_InvocationID];
    tc_normal_matrix[gl_InvocationID] = vc_normal_matrix[gl_InvocationID];
#endif
    if (gl_InvocationID == 0) {
        // outer level i belongs to the edge opposite vertex i
        gl_TessLevelOuter[0] = edge_level(1, 2);
        gl_TessLevelOuter[1] = edge_level(2, 0);
        gl_TessLevelOuter[2] = edge_level(0, 1);
        gl_TessLevelInner[0] = max(gl_TessLevelOuter[0], max(gl_TessLevelOuter[1], gl_TessLevelOuter[2]));
    }
}

#elif defined TESS_EVALUATION_SHADER

layout(triangles, equal_spacing, ccw) in;

in vec3 tc_position[];
in vec3 tc_normal[];
in vec2 tc_uv[];
in vec2 tc_uv1[];
in float tc_scale[];
#ifdef INSTANCED
in mat4 tc_model[];
in mat3 tc_normal_matrix[];
flat out mat3 v_normal_matrix;
#define PATCH_MODEL tc_model[0]
#else
#define PATCH_MODEL u_model
#endif

uniform float u_displace_scale;
uniform float u_height_offset;
// 1: move vertices (the displaced geometry); 0: keep them on the input surface but still
// carry the displaced surface's normals (compares normals at corresponding surface points,
// free of parallax and occlusion differences; bumpkit.verify's default)
uniform float u_move;

out vec3 v_world_pos;
out vec3 v_base_normal;
out vec2 v_uv0;
out vec2 v_uv1;
// the patch's surface derivatives, the same at all its vertices
out vec3 v_dp_du;
out vec3 v_dp_dv;
out vec3 v_dn_du;
out vec3 v_dn_dv;
out float v_sigma;     // per-vertex displacement factor (1, or the local texel scale)
out vec2 v_dsigma;     // its (u, v) derivatives on this patch
out float v_valid;

void main() {
    vec3 b = gl_TessCoord;
    vec3 p = b.x * tc_position[0] + b.y * tc_position[1] + b.z * tc_position[2];
    vec3 n_raw = b.x * tc_normal[0] + b.y * tc_normal[1] + b.z * tc_normal[2];
    vec2 uv = b.x * tc_uv[0] + b.y * tc_uv[1] + b.z * tc_uv[2];
    vec3 n = n_raw / max(length(n_raw), 1e-20);
    float sigma = b.x * tc_scale[0] + b.y * tc_scale[1] + b.z * tc_scale[2];
    v_sigma = sigma;

    vec3 e1 = tc_position[1] - tc_position[0];
    vec3 e2 = tc_position[2] - tc_position[0];
    vec3 m1 = tc_normal[1] - tc_normal[0];
    vec3 m2 = tc_normal[2] - tc_normal[0];
    vec2 d1 = tc_uv[1] - tc_uv[0];
    vec2 d2 = tc_uv[2] - tc_uv[0];
    float det = d1.x * d2.y - d2.x * d1.y;
    v_valid = 0.0;
    v_dp_du = v_dp_dv = v_dn_du = v_dn_dv = vec3(0.0);
    v_dsigma = vec2(0.0);
    if (abs(det) > 1e-12) {
        float r = 1.0 / det;
        // [dP/du; dP/dv] = 1/det [[dv2, -dv1], [-du2, du1]] [E1; E2]   (the course's formula)
        v_dp_du = (d2.y * e1 - d1.y * e2) * r;
        v_dp_dv = (d1.x * e2 - d2.x * e1) * r;
        v_dn_du = (d2.y * m1 - d1.y * m2) * r;
        v_dn_dv = (d1.x * m2 - d2.x * m1) * r;
        float g1 = tc_scale[1] - tc_scale[0];
        float g2 = tc_scale[2] - tc_scale[0];
        v_dsigma = vec2(d2.y * g1 - d1.y * g2, d1.x * g2 - d2.x * g1) * r;
        v_valid = 1.0;
    }
    float h = textureLod(u_height_map, uv, 0.0).r - u_height_offset;
    vec4 world = PATCH_MODEL * vec4(p + n * u_displace_scale * sigma * h * u_move, 1.0);
#ifdef INSTANCED
    v_normal_matrix = tc_normal_matrix[0];
#endif
    v_world_pos = world.xyz;
    v_base_normal = n_raw;
    v_uv0 = uv;
    v_uv1 = b.x * tc_uv1[0] + b.y * tc_uv1[1] + b.z * tc_uv1[2];
    gl_Position = u_proj * u_view * world;
}

#elif defined FRAGMENT_SHADER

in vec3 v_world_pos;
in vec3 v_base_normal;
in vec2 v_uv0;
in vec2 v_uv1;
in vec3 v_dp_du;
in vec3 v_dp_dv;
in vec3 v_dn_du;
in vec3 v_dn_dv;
in float v_sigma;
in vec2 v_dsigma;
in float v_valid;
uniform float u_move;

#include "lib_displace.glsl"

uniform vec4 u_base_color;
uniform float u_gloss;
uniform sampler2D u_base_map;
uniform sampler2D u_gloss_map;

out vec4 f_color;

void main() {
    DisplacedPatch q = DisplacedPatch(v_base_normal, v_uv0, v_dp_du, v_dp_dv, v_dn_du, v_dn_dv, v_sigma,
                                      v_dsigma, v_valid > 0.5);
    vec4 base = u_base_color;
#ifdef HAS_BASE_MAP
    base *= texture(u_base_map, uv_for(v_uv0, v_uv1, u_uvs_base, u_uvt_base));
#endif
    float gloss = u_gloss;
#ifdef HAS_GLOSS_MAP
    gloss *= texture(u_gloss_map, uv_for(v_uv0, v_uv1, u_uvs_gloss, u_uvt_gloss)).r;
#endif
    f_color = displaced_fragment(q, u_move, base, gloss, v_world_pos);
}

#endif

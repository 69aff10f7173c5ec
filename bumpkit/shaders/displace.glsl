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

void main() {
    vc_scale = in_scale;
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
    vec4 world = u_model * vec4(p + n * u_displace_scale * sigma * h * u_move, 1.0);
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

uniform float u_displace_scale;
uniform float u_height_offset;

uniform float u_move;

float height_at(vec2 uv) {
    return textureLod(u_height_map, uv, 0.0).r;
}

// Normal of S(u, v) = P + n s sigma (h - offset) at this fragment's (u, v): dS/du x dS/dv.
// h_u, h_v are central differences over one texel of the bilinear height; since bilinear
// interpolation and central differencing commute, this equals the bilinear interpolation
// of per-texel central differences, i.e. what a normal map made from the same height holds.
vec3 displaced_normal(out float ok) {
    float n_len = max(length(v_base_normal), 1e-20);
    vec3 n = v_base_normal / n_len;
    ok = 0.0;
    if (v_valid < 0.5) {
        return n;
    }
    float s = u_displace_scale;
    float h = height_at(v_uv0) - u_height_offset;
    vec2 texel = 1.0 / vec2(textureSize(u_height_map, 0));
    float h_u = (height_at(v_uv0 + vec2(texel.x, 0.0)) - height_at(v_uv0 - vec2(texel.x, 0.0))) / (2.0 * texel.x);
    float h_v = (height_at(v_uv0 + vec2(0.0, texel.y)) - height_at(v_uv0 - vec2(0.0, texel.y))) / (2.0 * texel.y);
    // derivative of the normalised normal: remove the component along n
    vec3 dn_du = (v_dn_du - n * dot(n, v_dn_du)) / n_len;
    vec3 dn_dv = (v_dn_dv - n * dot(n, v_dn_dv)) / n_len;
    float sg = v_sigma;
    // The base surface is the smooth one the interpolated normals describe (as shading
    // does), not the flat triangle: its (u, v) derivatives are the triangle's projected onto
    // the plane of n, so with no relief N_S = n, not the face normal.
    vec3 pu = v_dp_du - n * dot(n, v_dp_du);
    vec3 pv = v_dp_dv - n * dot(n, v_dp_dv);
    // Moved geometry (u_move = 1) is the offset surface itself, with the terms a finite
    // displacement adds on a curved base (h dn/du) and where the scale varies (h dsigma/du).
    // Unmoved (verification at the undisplaced points), the relief is the one a tangent-space
    // normal map can hold: to first order (only the height's slopes tilt the normal; the
    // dropped terms grow with the displacement, h s kappa and h s |grad sigma|, not with the
    // maps' errors), over the closest conformal layout: u along dP/du, v at right angles to
    // it on the side the UV orientation says, texels square with the triangle's area. A
    // normal map has no way to encode UV stretch or shear (the renderer's frame is
    // orthonormal), so they are not held against it; bumpkit.verify reports how much of the
    // layout is distorted instead.
    float finite = u_move;
    if (finite < 0.5) {
        vec3 area = cross(pu, pv);
        float a_len = length(area);
        float pu_len = length(pu);
        if (a_len > 1e-30 && pu_len > 1e-30) {
            float side = dot(area, n) < 0.0 ? -1.0 : 1.0;
            float c = sqrt(a_len);
            vec3 t_hat = pu / pu_len;
            vec3 b_hat = side * normalize(cross(n, t_hat));
            pu = c * t_hat;
            pv = c * b_hat;
        }
    }
    vec3 ds_du = pu + s * (sg * (finite * h * dn_du + h_u * n) + finite * v_dsigma.x * h * n);
    vec3 ds_dv = pv + s * (sg * (finite * h * dn_dv + h_v * n) + finite * v_dsigma.y * h * n);
    vec3 c = cross(ds_du, ds_dv);
    float c_len = length(c);
    if (c_len < 1e-20) {
        return n;
    }
    ok = 1.0;
    c /= c_len;
    return dot(c, n) < 0.0 ? -c : c;  // mirrored UVs flip du x dv; the surface side is n's
}

uniform vec3 u_camera_pos;
uniform vec4 u_base_color;
uniform float u_gloss;
uniform bool u_double_sided;
uniform sampler2D u_base_map;
uniform sampler2D u_gloss_map;

out vec4 f_color;

void main() {
    float ok;
    vec3 n = normalize(u_normal_matrix * displaced_normal(ok));
    if (u_double_sided && !gl_FrontFacing) {
        n = -n;
    }
#if defined OUTPUT_NORMAL
    f_color = vec4(n, ok > 0.5 ? 1.0 : 0.5);
#elif defined OUTPUT_DIFFUSE
    f_color = vec4(vec3(diffuse_term(n)), 1.0);
#else
    vec4 base = u_base_color;
#ifdef HAS_BASE_MAP
    base *= texture(u_base_map, uv_for(v_uv0, v_uv1, u_uvs_base, u_uvt_base));
#endif
    float gloss = u_gloss;
#ifdef HAS_GLOSS_MAP
    gloss *= texture(u_gloss_map, uv_for(v_uv0, v_uv1, u_uvs_gloss, u_uvt_gloss)).r;
#endif
    vec3 view_dir = normalize(u_camera_pos - v_world_pos);
    vec3 color = base.rgb * irradiance_term(n) + specular_term(n, view_dir, gloss);
    f_color = vec4(color, 1.0);
#endif
}

#endif

// The displacement pass without tessellation, for a mesh already as dense as the pass needs.
//
// displace.glsl tessellates each input triangle into about one segment per texel (or per
// pixel-sized patch). When every tessellation level would be 1 -- the vertices stay on the
// input surface (u_move = 0, bumpkit.verify's reference normals), or the mesh's edges are
// all shorter than a segment -- tessellation adds no geometry, only each patch's (u, v)
// derivatives, which its evaluation stage takes from the triangle's edges and UV deltas.
// Here the vertex stage moves the input vertices as the evaluation stage moves its corners,
// and the derivatives come from screen-space derivatives: within a triangle the model-space
// position P, the interpolated normal, the scale factor and the UVs are all affine in the
// same barycentric coordinates, so P = P0 + J (uv - uv0) and the differences of P and uv
// across a pixel quad (dFdx, dFdy; a quad's pixels all evaluate the same triangle) give
// J = [dP/du dP/dv] exactly, whatever the perspective, up to float rounding (likewise for
// the normal and the scale).
// Skipping tessellation matters on Mesa llvmpipe, whose tessellation stages run on one
// thread at several microseconds per patch, many times a plain triangle's cost.
// No base-colour or gloss map (bumpkit.render.displace picks displace.glsl for those);
// OUTPUT_NORMAL / OUTPUT_DIFFUSE / colour, INSTANCED as the surface pass.

#include "lib_lighting.glsl"
#include "lib_transform.glsl"

uniform sampler2D u_height_map;

#if defined VERTEX_SHADER

in vec3 in_position;
in vec3 in_normal;
in vec2 in_uv0;
in float in_scale;

uniform float u_displace_scale;
uniform float u_height_offset;
uniform float u_move;

out vec3 v_position;     // model space, undisplaced
out vec3 v_world_pos;    // world space, displaced
out vec3 v_base_normal;  // model space
out vec2 v_uv0;
out float v_sigma;
#ifdef INSTANCED
flat out mat3 v_normal_matrix;
#endif

void main() {
    v_position = in_position;
    v_base_normal = in_normal;
    v_uv0 = in_uv0;
    v_sigma = in_scale;
#ifdef INSTANCED
    v_normal_matrix = NORMAL_MATRIX;
#endif
    // as displace.glsl's evaluation stage moves a patch corner
    vec3 n = in_normal / max(length(in_normal), 1e-20);
    float h = textureLod(u_height_map, in_uv0, 0.0).r - u_height_offset;
    vec4 world = MODEL_MATRIX * vec4(in_position + n * u_displace_scale * in_scale * h * u_move, 1.0);
    v_world_pos = world.xyz;
    gl_Position = u_proj * u_view * world;
}

#elif defined FRAGMENT_SHADER

in vec3 v_position;
in vec3 v_world_pos;
in vec3 v_base_normal;
in vec2 v_uv0;
in float v_sigma;
uniform float u_move;
uniform vec4 u_base_color;
uniform float u_gloss;

#include "lib_displace.glsl"

out vec4 f_color;

void main() {
    vec3 px = dFdx(v_position);
    vec3 py = dFdy(v_position);
    vec2 ax = dFdx(v_uv0);
    vec2 ay = dFdy(v_uv0);
    vec3 nx = dFdx(v_base_normal);  // (derivatives in uniform control flow only)
    vec3 ny = dFdy(v_base_normal);
    float sx = dFdx(v_sigma);
    float sy = dFdy(v_sigma);
    // [px py] = J [ax ay]  ->  J = [px py] [ax ay]^-1
    float det = ax.x * ay.y - ay.x * ax.y;
    // a degenerate UV triangle: its UV steps across the quad are parallel
    bool valid = abs(det) > 1e-6 * length(ax) * length(ay) && det != 0.0;
    vec3 dp_du = vec3(0.0);
    vec3 dp_dv = vec3(0.0);
    vec3 dn_du = vec3(0.0);
    vec3 dn_dv = vec3(0.0);
    vec2 dsigma = vec2(0.0);
    if (valid) {
        float r = 1.0 / det;
        dp_du = (ay.y * px - ax.y * py) * r;
        dp_dv = (ax.x * py - ay.x * px) * r;
        dn_du = (ay.y * nx - ax.y * ny) * r;
        dn_dv = (ax.x * ny - ay.x * nx) * r;
        dsigma = vec2(ay.y * sx - ax.y * sy, ax.x * sy - ay.x * sx) * r;
    }
    DisplacedPatch q = DisplacedPatch(v_base_normal, v_uv0, dp_du, dp_dv, dn_du, dn_dv, v_sigma, dsigma, valid);
    f_color = displaced_fragment(q, u_move, u_base_color, u_gloss, v_world_pos);
}

#endif

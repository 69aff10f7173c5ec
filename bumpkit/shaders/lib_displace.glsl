// The displaced surface's normal at a fragment, shared by the displacement passes:
// displace.glsl (tessellated, the moved geometry or its normals at the undisplaced points)
// and displace_surface.glsl (no tessellation: the normals at the undisplaced points only,
// the patch derivatives taken from screen-space derivatives). Fragment stage only.

uniform float u_displace_scale;
uniform float u_height_offset;
uniform bool u_double_sided;
uniform vec3 u_camera_pos;

#ifdef INSTANCED
flat in mat3 v_normal_matrix;
#define FRAGMENT_NORMAL_MATRIX v_normal_matrix
#else
#define FRAGMENT_NORMAL_MATRIX u_normal_matrix
#endif

// What the normal needs of the patch (an input triangle) at this fragment, in model space.
struct DisplacedPatch {
    vec3 base_normal;  // the interpolated vertex normal (not normalised)
    vec2 uv;           // TEXCOORD_0
    vec3 dp_du;        // the triangle's position derivatives in (u, v)
    vec3 dp_dv;
    vec3 dn_du;        // and its normal's
    vec3 dn_dv;
    float sigma;       // per-vertex displacement factor (1, or the local texel scale)
    vec2 dsigma;       // its (u, v) derivatives
    bool valid;        // false: the UV triangle is degenerate (no derivatives)
};

float height_at(vec2 uv) {
    return textureLod(u_height_map, uv, 0.0).r;
}

// Normal of S(u, v) = P + n s sigma (h - offset) at this fragment's (u, v): dS/du x dS/dv
// (``finite``: 1 for the moved geometry, 0 at the undisplaced points; see below).
// h_u, h_v are central differences over one texel of the bilinear height; since bilinear
// interpolation and central differencing commute, this equals the bilinear interpolation
// of per-texel central differences, i.e. what a normal map made from the same height holds.
vec3 displaced_normal(DisplacedPatch q, float finite, out float ok) {
    float n_len = max(length(q.base_normal), 1e-20);
    vec3 n = q.base_normal / n_len;
    ok = 0.0;
    if (!q.valid) {
        return n;
    }
    float s = u_displace_scale;
    float h = height_at(q.uv) - u_height_offset;
    vec2 texel = 1.0 / vec2(textureSize(u_height_map, 0));
    float h_u = (height_at(q.uv + vec2(texel.x, 0.0)) - height_at(q.uv - vec2(texel.x, 0.0))) / (2.0 * texel.x);
    float h_v = (height_at(q.uv + vec2(0.0, texel.y)) - height_at(q.uv - vec2(0.0, texel.y))) / (2.0 * texel.y);
    // derivative of the normalised normal: remove the component along n
    vec3 dn_du = (q.dn_du - n * dot(n, q.dn_du)) / n_len;
    vec3 dn_dv = (q.dn_dv - n * dot(n, q.dn_dv)) / n_len;
    float sg = q.sigma;
    // The base surface is the smooth one the interpolated normals describe (as shading
    // does), not the flat triangle: its (u, v) derivatives are the triangle's projected onto
    // the plane of n, so with no relief N_S = n, not the face normal.
    vec3 pu = q.dp_du - n * dot(n, q.dp_du);
    vec3 pv = q.dp_dv - n * dot(n, q.dp_dv);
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
    vec3 ds_du = pu + s * (sg * (finite * h * dn_du + h_u * n) + finite * q.dsigma.x * h * n);
    vec3 ds_dv = pv + s * (sg * (finite * h * dn_dv + h_v * n) + finite * q.dsigma.y * h * n);
    vec3 c = cross(ds_du, ds_dv);
    float c_len = length(c);
    if (c_len < 1e-20) {
        return n;
    }
    ok = 1.0;
    c /= c_len;
    return dot(c, n) < 0.0 ? -c : c;  // mirrored UVs flip du x dv; the surface side is n's
}

// The fragment's output: the displaced surface's world-space normal (OUTPUT_NORMAL; coverage
// 0.5 where it has none), its diffuse term (OUTPUT_DIFFUSE), or the colour ``base`` and
// ``gloss`` take under the lights.
vec4 displaced_fragment(DisplacedPatch q, float finite, vec4 base, float gloss, vec3 world_pos) {
    float ok;
    vec3 n = normalize(FRAGMENT_NORMAL_MATRIX * displaced_normal(q, finite, ok));
    if (u_double_sided && !gl_FrontFacing) {
        n = -n;
    }
#if defined OUTPUT_NORMAL
    return vec4(n, ok > 0.5 ? 1.0 : 0.5);
#elif defined OUTPUT_DIFFUSE
    return vec4(vec3(diffuse_term(n)), 1.0);
#else
    vec3 view_dir = normalize(u_camera_pos - world_pos);
    return vec4(base.rgb * irradiance_term(n) + specular_term(n, view_dir, gloss), 1.0);
#endif
}

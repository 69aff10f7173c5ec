// Tangent-space normal mapping (the course's "bump mapping", step 3), glTF 2.0 rules.
//   (NORMAL_FRAME_MIKKTSPACE: MikkTSpace's unnormalised per-pixel frame instead, see below.)
//   T is re-orthogonalised against the interpolated N (Gram-Schmidt),
//   B = w * cross(N, T)  (glTF 2.0 3.7.2.1: bitangent = cross(normal, tangent.xyz) * w),
//   N' = normalize(mat3(T, B, N) * n_map), n_map = (texel * 2 - 1) * (scale, scale, 1).
// The course's listing uses transpose(mat3(T, B, N)) and B = cross(T, N) and skips the
// [0,1] -> [-1,1] decode; those are the classic mistakes (they rotate the wrong way and flip
// the bitangent), so this follows the glTF specification instead.
// u_green_sign is +1 for OpenGL-convention maps (green = +Y = towards the image top) and -1
// for DirectX ones (bumpkit.conventions.GREEN_SIGN).
// u_normal_uv_frame turns the decoded x/y from the texture's axes into the tangent frame's
// when a texture transform rotates (or mirrors) the normal map: the tangents follow the
// untransformed UVs, so without it the relief is lit turned by the rotation. It is the
// orthogonal part of the transform, transposed (bumpkit.render.materials.normal_uv_frame);
// identity when the map is not transformed.

uniform sampler2D u_normal_map;
uniform float u_normal_scale;
uniform float u_green_sign;
uniform mat2 u_normal_uv_frame;

vec3 decode_normal_texel(vec3 texel) {
    vec3 n = texel * 2.0 - 1.0;
    n.y *= u_green_sign;
    n.xy = u_normal_uv_frame * (n.xy * u_normal_scale);
    return n;
}

vec3 perturb_normal(vec3 normal, vec4 tangent, vec2 uv) {
#ifdef NORMAL_FRAME_MIKKTSPACE
    // MikkTSpace's per-pixel reconstruction (mikktspace.h): the interpolated T and N as they
    // are, not normalised; B = w * cross(N, T). What a baker synced to MikkTSpace inverts.
    vec3 Bm = (tangent.w < 0.0 ? -1.0 : 1.0) * cross(normal, tangent.xyz);
    return normalize(mat3(tangent.xyz, Bm, normal) * decode_normal_texel(texture(u_normal_map, uv).rgb));
#endif
    vec3 N = normalize(normal);
    vec3 T = tangent.xyz - dot(tangent.xyz, N) * N;
    float len_t = length(T);
    if (len_t < 1e-8) {
        return N;  // no usable tangent at this fragment: unperturbed normal
    }
    T /= len_t;
    vec3 B = (tangent.w < 0.0 ? -1.0 : 1.0) * cross(N, T);
    vec3 n_map = decode_normal_texel(texture(u_normal_map, uv).rgb);
    return normalize(mat3(T, B, N) * n_map);
}

// The shading normal: N' from the normal map when HAS_NORMAL_MAP is defined, else the
// interpolated normal, normalised.
vec3 shading_normal(vec3 normal, vec4 tangent, vec2 uv) {
#ifdef HAS_NORMAL_MAP
    return perturb_normal(normal, tangent, uv);
#else
    return normalize(normal);
#endif
}

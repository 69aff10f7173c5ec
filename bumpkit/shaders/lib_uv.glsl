// Per-map texture coordinates: each map samples its own UV set (glTF texCoord: 0 = TEXCOORD_0,
// 1 = TEXCOORD_1) through its own affine transform (glTF KHR_texture_transform), both set per
// map by bumpkit.render.materials.MaterialTextures.set_uniforms:
//   u_uvs_NAME  the set, 0.0 or 1.0
//   u_uvt_NAME  the (3, 3) transform of bumpkit's internal v-up UVs, identity when the file
//               has none; bumpkit.render.gltfmaterial.texture_transform_matrix derives it from
//               the extension's v-down definition, once
// NAME is base, normal, gloss, alpha, emissive, occlusion or metallic (bumpkit.render.materials.UV_MAPS). A program
// that reads TEXCOORD_1 for these maps is compiled with NEEDS_UV1 and declares in_uv1.

uniform mat3 u_uvt_base;
uniform mat3 u_uvt_normal;
uniform mat3 u_uvt_gloss;
uniform mat3 u_uvt_alpha;
uniform mat3 u_uvt_emissive;
uniform mat3 u_uvt_occlusion;
uniform mat3 u_uvt_metallic;
uniform float u_uvs_base;
uniform float u_uvs_normal;
uniform float u_uvs_gloss;
uniform float u_uvs_alpha;
uniform float u_uvs_emissive;
uniform float u_uvs_occlusion;
uniform float u_uvs_metallic;

// The coordinates a map samples at: its set's UVs, transformed.
vec2 uv_for(vec2 uv0, vec2 uv1, float uv_set, mat3 transform) {
    vec2 uv = uv_set > 0.5 ? uv1 : uv0;
    return (transform * vec3(uv, 1.0)).xy;
}

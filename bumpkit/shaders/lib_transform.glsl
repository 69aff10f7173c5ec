// The mesh passes' transforms, set by bumpkit.render.frame.set_frame_uniforms:
// clip = u_proj * u_view * u_model * position; u_normal_matrix = inverse(transpose(mat3(u_model)))
// carries normals.

uniform mat4 u_model;
uniform mat4 u_view;
uniform mat4 u_proj;
uniform mat3 u_normal_matrix;

// INSTANCED (the surface pass drawing many placements of one mesh in one call): the model
// and normal matrices are per-instance attributes (bumpkit.render.instancing) instead of
// the uniforms; MODEL_MATRIX / NORMAL_MATRIX name whichever applies.
#if defined INSTANCED && defined VERTEX_SHADER
in mat4 in_model;
in mat3 in_normal_matrix;
#define MODEL_MATRIX in_model
#define NORMAL_MATRIX in_normal_matrix
#else
#define MODEL_MATRIX u_model
#define NORMAL_MATRIX u_normal_matrix
#endif

// Tangents lie in the surface, so they transform with the model matrix, not the normal
// matrix. The stored handedness w is multiplied by sign(det(model)): a mirroring matrix
// maps the bitangent B to M B, while cross(N', T') = det(M) M (N x T), so w * cross(N', T')
// stays M B only with w flipped (bumpkit.mesh.transform says the same for baked meshes).
vec4 model_tangent(vec4 tangent) {
    mat3 m = mat3(MODEL_MATRIX);
    return vec4(m * tangent.xyz, determinant(m) < 0.0 ? -tangent.w : tangent.w);
}

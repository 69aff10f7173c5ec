// The mesh passes' transforms, set by bumpkit.render.frame.set_frame_uniforms:
// clip = u_proj * u_view * u_model * position; u_normal_matrix = inverse(transpose(mat3(u_model)))
// carries normals.

uniform mat4 u_model;
uniform mat4 u_view;
uniform mat4 u_proj;
uniform mat3 u_normal_matrix;

// Tangents lie in the surface, so they transform with the model matrix, not the normal
// matrix. The stored handedness w is multiplied by sign(det(model)): a mirroring matrix
// maps the bitangent B to M B, while cross(N', T') = det(M) M (N x T), so w * cross(N', T')
// stays M B only with w flipped (bumpkit.mesh.transform says the same for baked meshes).
vec4 model_tangent(vec4 tangent) {
    mat3 m = mat3(u_model);
    return vec4(m * tangent.xyz, determinant(m) < 0.0 ? -tangent.w : tangent.w);
}

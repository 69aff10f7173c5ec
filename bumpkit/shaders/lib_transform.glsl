// The mesh passes' transforms, set by bumpkit.render.surface.set_frame_uniforms:
// clip = u_proj * u_view * u_model * position; u_normal_matrix = inverse(transpose(mat3(u_model)))
// carries normals.

uniform mat4 u_model;
uniform mat4 u_view;
uniform mat4 u_proj;
uniform mat3 u_normal_matrix;

// Tangents lie in the surface, so they transform with the model matrix, not the normal
// matrix; glTF's handedness w is carried as is.
vec4 model_tangent(vec4 tangent) {
    return vec4(mat3(u_model) * tangent.xyz, tangent.w);
}

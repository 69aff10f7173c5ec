// Vertex stage shared by the post-process passes: one triangle covering the viewport,
// generated from gl_VertexID (no vertex buffer). Fragments address texels with
// texelFetch(gl_FragCoord), so sampling is exact and the pass reads texel centres only.

#if defined VERTEX_SHADER
void main() {
    vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
    gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
#endif

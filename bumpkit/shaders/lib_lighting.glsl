// Ambient + Lambert diffuse + Blinn-Phong specular under a directional key light (plus a
// diffuse fill). u_light_dir points *towards* the light, world space, unit length.
// Gloss g in [0, 1] scales the specular term (the course's gloss map) and sets its
// sharpness through glTF's roughness r = 1 - g: Blinn-Phong exponent 2 / a^2 - 2 with
// a = r^2 (the Beckmann-equivalent exponent), so g = 1 is a mirror-like highlight.

uniform vec3 u_light_dir;
uniform vec3 u_light_color;
uniform vec3 u_ambient;
uniform float u_specular;
// A second, diffuse-only fill light (black when the light has none): the default camera
// rig puts it low on the other side, so the key's shadow side is not black.
uniform vec3 u_fill_dir;
uniform vec3 u_fill_color;

float diffuse_term(vec3 n) {
    return max(dot(n, u_light_dir), 0.0);
}

// ambient + key diffuse + fill diffuse: the light arriving at the surface
vec3 irradiance_term(vec3 n) {
    return u_ambient + diffuse_term(n) * u_light_color + max(dot(n, u_fill_dir), 0.0) * u_fill_color;
}

float blinn_phong_exponent(float gloss) {
    float r = clamp(1.0 - gloss, 0.03, 1.0);
    float a = r * r;
    return max(2.0 / (a * a) - 2.0, 1.0);
}

vec3 specular_term(vec3 n, vec3 view_dir, float gloss) {
    if (dot(n, u_light_dir) <= 0.0) {
        return vec3(0.0);
    }
    vec3 h = normalize(u_light_dir + view_dir);
    float e = blinn_phong_exponent(gloss);
    // (e + 8) / 8: the usual normalisation so sharper highlights are not just dimmer
    float s = (e + 8.0) / 8.0 * pow(max(dot(n, h), 0.0), e) * dot(n, u_light_dir);
    return u_specular * gloss * s * u_light_color;
}

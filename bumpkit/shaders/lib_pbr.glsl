// The glTF 2.0 metallic-roughness BRDF under image-based lighting, as the Khronos glTF Sample
// Viewer evaluates it (glTF 2.0 spec appendix B; the viewer's ibl.glsl / brdf.glsl):
//   c_diff = lerp(base.rgb, black, metallic), F0 = lerp(0.04, base.rgb, metallic), alpha = roughness^2
//   specular: split sum, prefiltered radiance(R, lod = roughness * (levels - 1)) x (k_S A + B),
//             k_S = F0 + (max(1 - roughness, F0) - F0) (1 - n.v)^5 (Schlick with roughness)
//   diffuse:  irradiance(n) x (c_diff (1 - FssEss + FmsEms) + FmsEms), the multiple-scattering
//             energy compensation of Fdez-Aguera (JCGT 2019) the viewer uses
// (A, B) is the BRDF LUT (GGX, height-correlated Smith), computed with the prefiltered maps by
// bumpkit.render.ibl; irradiance is the cosine-weighted mean radiance (E / pi), so a white
// rough dielectric in a uniform environment of radiance L reflects about L.
// The environment is equirectangular; equirect_uv is the GLSL form of bumpkit.render.ibl's
// one mapping: u = 0.5 + atan(d.x, -d.z) / 2pi, and t = 0.5 + asin(d.y) / pi (row 0 = +Y is
// uploaded at t = 1).

uniform sampler2D u_env_specular;   // mip level i: GGX-prefiltered for roughness i / (levels - 1)
uniform sampler2D u_env_irradiance;
uniform sampler2D u_brdf_lut;       // (n.v, roughness) -> (A, B)
uniform float u_env_levels;
uniform float u_env_intensity;
uniform mat3 u_env_rotation;        // world -> environment (turns the environment about +Y)

const float PI = 3.14159265358979;
const float DIELECTRIC_F0 = 0.04;  // glTF 2.0: ior 1.5

vec2 equirect_uv(vec3 d) {
    d = normalize(u_env_rotation * d);
    return vec2(0.5 + atan(d.x, -d.z) / (2.0 * PI), 0.5 + asin(clamp(d.y, -1.0, 1.0)) / PI);
}

// Schlick's Fresnel with the roughness-dependent grazing term (Fdez-Aguera), as the viewer
vec3 fresnel_schlick_roughness(vec3 f0, float n_dot_v, float roughness) {
    vec3 fr = max(vec3(1.0 - roughness), f0) - f0;
    return f0 + fr * pow(1.0 - n_dot_v, 5.0);
}

// Light leaving the surface towards v, from the environment (linear radiance)
vec3 ibl_radiance(vec3 n, vec3 v, vec3 base, float metallic, float roughness) {
    float n_dot_v = clamp(dot(n, v), 0.0, 1.0);
    vec3 f0 = mix(vec3(DIELECTRIC_F0), base, metallic);
    vec3 c_diff = mix(base, vec3(0.0), metallic);
    vec2 f_ab = texture(u_brdf_lut, clamp(vec2(n_dot_v, roughness), 0.0, 1.0)).rg;
    vec3 k_s = fresnel_schlick_roughness(f0, n_dot_v, roughness);
    vec3 fss_ess = k_s * f_ab.x + f_ab.y;
    vec3 r = reflect(-v, n);
    vec3 specular_light = textureLod(u_env_specular, equirect_uv(r), roughness * (u_env_levels - 1.0)).rgb;
    vec3 irradiance = texture(u_env_irradiance, equirect_uv(n)).rgb;
    float e_ms = 1.0 - (f_ab.x + f_ab.y);
    vec3 f_avg = f0 + (1.0 - f0) / 21.0;
    vec3 fms_ems = e_ms * fss_ess * f_avg / (1.0 - f_avg * e_ms);
    vec3 k_d = c_diff * (1.0 - fss_ess + fms_ems);
    return u_env_intensity * (specular_light * fss_ess + (fms_ems + k_d) * irradiance);
}

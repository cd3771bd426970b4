#version 330
// The natural look's skin, lips, teeth and mouth: wrap-lit diffuse (light bleeds further
// in red, a cheap stand-in for subsurface scattering), GGX specular with Fresnel and a
// roughness per region, the environment's irradiance darkened by the baked occlusion,
// furrows bending the normal (fold.glsl) and pores in close-ups.

#include "crease.glsl"
#include "fold.glsl"
#include "noise.glsl"
#include "lighting.glsl"

uniform mat4 u_view;
uniform int u_perspective;
uniform vec3 u_wrap;
uniform float u_f0;
uniform float u_occlusion;
uniform float u_pores;        // pore depth, head units
uniform float u_pore_size;
uniform float u_sheen;        // 1: the skin mirrors the environment faintly at grazing angles

in vec3 v_eye_pos;
in vec3 v_normal;
in vec3 v_albedo;
in vec4 v_skin;
in vec3 v_rest;
in vec4 v_crease;
in vec4 v_along;

out vec4 f_color;

vec3 diffuse_light(vec3 n, vec3 l, vec3 color) {
    float d = dot(n, l);
    return color * max((vec3(d) + u_wrap) / ((1.0 + u_wrap) * (1.0 + u_wrap)), 0.0);
}

void main() {
    vec3 n = normalize(gl_FrontFacing ? v_normal : -v_normal);
    vec3 v = u_perspective == 1 ? normalize(-v_eye_pos) : vec3(0.0, 0.0, 1.0);
    float height = fold_height(v_crease, v_along);
    // pores only where a pixel is smaller than a pore (they would only shimmer otherwise)
    float footprint = length(fwidth(v_rest));
    float pore_fade = v_skin.w * clamp(2.0 - footprint / (0.35 * u_pore_size), 0.0, 1.0);
    if (pore_fade > 0.0) {
        height += pore_fade * u_pores * (value_noise(v_rest / u_pore_size) - 0.5);
    }
    if (height != 0.0) {
        // bump mapping by the surface gradient of the height (Mikkelsen 2010)
        vec3 dpdx = dFdx(v_eye_pos), dpdy = dFdy(v_eye_pos);
        vec3 r1 = cross(dpdy, n), r2 = cross(n, dpdx);
        float det = dot(dpdx, r1);
        vec3 grad = sign(det) * (dFdx(height) * r1 + dFdy(height) * r2);
        n = normalize(abs(det) * n - grad);
    }
    float occlusion = mix(1.0, v_skin.x * v_skin.x, u_occlusion);
    float roughness = v_skin.y;
    vec3 albedo = v_albedo;
    vec3 diffuse = diffuse_light(n, u_key_dir, u_key_color) + diffuse_light(n, u_fill_dir, u_fill_color)
                 + diffuse_light(n, u_rim_dir, u_rim_color) * 0.6;
    vec3 ambient = sh_irradiance(n * mat3(u_view)) * (occlusion / PI);
    // occlusion also stands for the light a cavity's walls keep from the direct lights
    vec3 color = albedo * (diffuse * mix(1.0, occlusion, 0.6) + ambient);
    float spec_occlusion = clamp(occlusion * 1.4 - 0.2, 0.0, 1.0);
    float f0 = mix(u_f0, 0.02, v_skin.z);
    vec3 spec = u_key_color * ggx_specular(n, v, u_key_dir, roughness, f0)
              + u_fill_color * ggx_specular(n, v, u_fill_dir, roughness, f0)
              + u_rim_color * ggx_specular(n, v, u_rim_dir, roughness * 0.8, f0);
    // a faint sheen of the environment at grazing angles
    float fresnel = f0 + (1.0 - f0) * pow(1.0 - max(dot(n, v), 0.0), 5.0);
    spec += fresnel * sh_irradiance(reflect(-v, n) * mat3(u_view)) * (0.25 / PI) * (1.0 - roughness) * u_sheen;
    color += spec * spec_occlusion;
    f_color = encoded(color);
}

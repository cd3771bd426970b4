#version 330
// Hair strands: Kajiya-Kay diffuse and two shifted specular lobes (Scheuermann 2004)
// from the key light, the environment's light, darker at the root; alpha by coverage.

#include "lighting.glsl"

uniform mat4 u_view;
uniform int u_perspective;
uniform vec3 u_hair_color;    // linear
uniform vec3 u_lash_color;

in vec3 v_tangent;
in vec3 v_eye_pos;
in float v_along;
in float v_coverage;
in float v_kind;

out vec4 f_color;

float strand_spec(vec3 t, vec3 h, float e) {
    float th = dot(t, h);
    return smoothstep(-1.0, 0.0, th) * pow(sqrt(max(1.0 - th * th, 0.0)), e);
}

void main() {
    vec3 t = normalize(v_tangent);
    vec3 v = u_perspective == 1 ? normalize(-v_eye_pos) : vec3(0.0, 0.0, 1.0);
    vec3 base = mix(u_hair_color, u_lash_color, v_kind) * mix(0.55, 1.0, v_along);
    vec3 color = vec3(0.0);
    vec3 dirs[3] = vec3[3](u_key_dir, u_fill_dir, u_rim_dir);
    vec3 cols[3] = vec3[3](u_key_color, u_fill_color, u_rim_color);
    for (int i = 0; i < 3; i++) {
        float tl = dot(t, dirs[i]);
        float diffuse = sqrt(max(1.0 - tl * tl, 0.0));
        vec3 h = normalize(dirs[i] + v);
        float spec = 0.05 * strand_spec(t, h, 80.0);
        color += cols[i] * (base * diffuse * 0.6 + vec3(spec) + base * 0.6 * strand_spec(t, h, 20.0));
    }
    color += base * sh_irradiance(normalize(cross(t, cross(v, t)) + 1e-4) * mat3(u_view)) * (0.8 / PI);
    float alpha = clamp(v_coverage * mix(1.0, 0.4, v_along * v_along), 0.0, 1.0);
    f_color = vec4(tone_map(color), alpha);
}

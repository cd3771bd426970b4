#version 330
// The natural look's eyes: pupil, iris and sclera told apart per pixel by the angle from
// the eye's axis (so the limbus is round whatever the mesh), an iris of radial fibres
// with a dark limbal ring, the lids' shadow (baked occlusion) and a wet cornea that
// mirrors the key and fill lights as sharp highlights.

#include "lighting.glsl"

uniform mat4 u_view;
uniform int u_perspective;
uniform float u_occlusion;
uniform float u_iris_angle;    // angle from the axis to the limbus (radians)
uniform float u_pupil_angle;
uniform vec3 u_iris_color;     // linear
uniform vec3 u_sclera_color;
uniform float u_limbus;
uniform float u_fibres;
uniform float u_cornea_roughness;
uniform float u_sclera_roughness;
uniform float u_catch_size;     // angular radius of a light's reflection on the cornea (radians)
uniform float u_catch_strength;

// the key or fill light mirrored by the cornea: a small bright disc, as a softbox shows
float catch_light(vec3 n, vec3 v, vec3 l) {
    float c = dot(n, normalize(v + l));
    float edge = cos(0.5 * u_catch_size);
    float fw = max(fwidth(c), 1e-5);
    return smoothstep(edge - fw, edge + fw, c);
}

in vec3 v_eye_pos;
in vec3 v_normal;
in vec3 v_albedo;
in vec4 v_skin;
in vec4 v_eye;                 // direction on the eye; w: the lids' shadow

out vec4 f_color;

float ihash(float x) {
    return fract(sin(x * 127.1) * 43758.5453);
}

void main() {
    vec3 n = normalize(gl_FrontFacing ? v_normal : -v_normal);
    vec3 v = u_perspective == 1 ? normalize(-v_eye_pos) : vec3(0.0, 0.0, 1.0);
    vec3 d = normalize(v_eye.xyz);
    float angle = acos(clamp(d.z, -1.0, 1.0));
    float r = angle / u_iris_angle;               // 1 at the limbus
    float aa = max(fwidth(r), 1e-3);
    float on_iris = 1.0 - smoothstep(1.0 - aa, 1.0 + aa, r);
    // the sclera greys a little towards the corners, where it curves away
    vec3 albedo = u_sclera_color * mix(1.0, 0.8, smoothstep(1.2, 3.0, r));
    if (on_iris > 0.0) {    // the iris's fibres only where there is iris (most eye pixels are sclera)
        float theta = atan(d.y, d.x);
        // radial fibres: streaks at many angles, of varying brightness, wavy along the radius
        float s = theta * 38.0 / PI + 0.6 * sin(r * 9.0 + theta * 5.0);
        float cell = floor(s);
        float streak = mix(ihash(cell), ihash(cell + 1.0), smoothstep(0.2, 0.8, fract(s)));
        float fibre = 1.0 + u_fibres * (streak - 0.5) * 1.4;
        float p = u_pupil_angle / u_iris_angle;
        vec3 iris = u_iris_color * fibre;
        iris *= mix(1.35, 1.0, smoothstep(p, p + 0.25, r));              // a lighter collarette
        iris *= 1.0 - u_limbus * smoothstep(0.72, 1.0, r);              // the limbal ring
        iris *= smoothstep(p - aa, p + aa, r);                          // the pupil
        albedo = mix(albedo, iris, on_iris);
    }
    float occlusion = mix(1.0, v_eye.w, u_occlusion);   // the lids' shadow, this frame
    vec3 diffuse = u_key_color * max(dot(n, u_key_dir), 0.0) + u_fill_color * max(dot(n, u_fill_dir), 0.0);
    vec3 ambient = sh_irradiance(n * mat3(u_view)) / PI;
    vec3 color = albedo * (diffuse * occlusion + ambient * occlusion);
    float roughness = mix(u_sclera_roughness, u_cornea_roughness, on_iris);
    vec3 spec = u_key_color * ggx_specular(n, v, u_key_dir, roughness, 0.025)
              + u_fill_color * ggx_specular(n, v, u_fill_dir, roughness, 0.025);
    color += spec * occlusion;
    float wet = u_catch_strength * mix(0.35, 1.0, occlusion);
    color += wet * (u_key_color * catch_light(n, v, u_key_dir) + 0.35 * u_fill_color * catch_light(n, v, u_fill_dir));
    f_color = encoded(color);
}

#version 330
#include "crease.glsl"
// The natural look's surfaces (skin and eyes): positions and normals to eye space, the
// per-vertex albedo (regions blended, linear) with the frame's blush and pallor, and the
// data the fragment shaders need: occlusion, roughness, the wet lid margin, the rest
// position for solid noise and the furrows, and where an eye vertex lies on its eye.

uniform mat4 u_view;
uniform mat4 u_proj;
uniform float u_blush;
uniform vec3 u_blush_color;
uniform float u_blush_strength;
uniform float u_pallor;
uniform float u_pallor_desaturate;
uniform float u_pallor_lighten;

in vec3 in_position;
in vec3 in_normal;
in vec3 in_albedo;            // linear
in vec4 in_skin;              // occlusion, roughness, wet margin, skin (0/1)
in vec3 in_surface;           // blush weight, skin, cornea
in vec4 in_eye;               // direction on the eye (eye frame), 1 on an eye
in vec3 in_crease;
in vec3 in_rest;

out vec3 v_eye_pos;
out vec3 v_normal;
out vec3 v_albedo;
out vec4 v_skin;
out vec4 v_eye;
out vec3 v_rest;
out vec4 v_crease;
out vec4 v_along;

void main() {
    vec4 eye = u_view * vec4(in_position, 1.0);
    vec3 base = in_albedo;
    // blush and pallor as the faces look has them, on linear colour
    float blush = clamp(u_blush * u_blush_strength * in_surface.x, 0.0, 1.0);
    base = mix(base, pow(u_blush_color, vec3(2.2)), blush);
    float grey = dot(base, vec3(0.2126, 0.7152, 0.0722));
    vec3 pale = mix(mix(base, vec3(grey), u_pallor_desaturate), vec3(1.0), u_pallor_lighten);
    v_albedo = mix(base, pale, u_pallor * in_surface.y);
    v_eye_pos = eye.xyz;
    v_normal = mat3(u_view) * in_normal;
    v_skin = in_skin;
    v_eye = in_eye;
    v_rest = in_rest;
    v_crease = crease_weights(in_crease);
    v_along = crease_along(in_rest);
    gl_Position = u_proj * eye;
}

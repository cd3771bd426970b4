#version 330
// The natural look's skin, lips, teeth and mouth per pixel: skin_light.glsl on a normal
// bent by the furrows (fold.glsl) and, in close-ups, the pores.

#include "crease.glsl"
#include "fold.glsl"
#include "noise.glsl"
#include "lighting.glsl"
#include "skin_light.glsl"

uniform int u_perspective;
uniform float u_pores;        // pore depth, head units
uniform float u_pore_size;

in vec3 v_eye_pos;
in vec3 v_normal;
in vec3 v_albedo;
in vec4 v_skin;
in vec3 v_rest;
in vec4 v_crease;
in vec4 v_along;

out vec4 f_color;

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
    vec3 color = skin_color(v_albedo, n, v, v_skin);
    f_color = encoded(color);
}

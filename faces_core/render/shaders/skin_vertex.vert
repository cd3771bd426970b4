#version 330
// The natural look's live tier: the skin lit per vertex (skin_light.glsl) and tone-mapped
// there, so the fragment shader is as cheap as the faces look's Gouraud shading. Drawn
// with back faces culled, it lights the side SIDE of each vertex: the front (1), or the
// back (-1) for the facets whose inside can show (sides.py), drawn again culling the
// front. Compiled with CREASES 1 for the facets of compressed skin, it also hands the
// furrows (crease.glsl) to the fragment shader. The eyes keep their per-pixel shader;
// pores need pixels and are left to the offline renders.

#ifndef SIDE
#define SIDE 1
#endif
#include "crease.glsl"
#include "fold.glsl"
#include "lighting.glsl"
#include "skin_light.glsl"
#include "tint.glsl"

uniform mat4 u_proj;
uniform int u_perspective;

in vec3 in_position;
in vec3 in_normal;
in vec3 in_albedo;
in vec4 in_skin;
in vec3 in_surface;
in vec3 in_crease;
in vec3 in_rest;

out vec4 v_color;
out vec3 v_eye_pos;
out vec3 v_normal;
out vec4 v_crease;
out vec4 v_along;

void main() {
    vec4 eye = u_view * vec4(in_position, 1.0);
    vec3 n = float(SIDE) * normalize(mat3(u_view) * in_normal);
    vec3 v = u_perspective == 1 ? normalize(-eye.xyz) : vec3(0.0, 0.0, 1.0);
    v_color = encoded(skin_color(tinted_albedo(in_albedo, in_surface), n, v, in_skin));
    v_eye_pos = eye.xyz;
    v_normal = n;
    v_crease = fold_weights(in_crease);
    v_along = crease_along(in_rest);
    gl_Position = u_proj * eye;
}

#version 330
// The natural look's live tier: the skin lit per vertex (skin_light.glsl) and tone-mapped
// there, so the fragment shader is as cheap as the faces look's Gouraud shading. Drawn
// with back faces culled, it lights the side SIDE of each vertex: the front (1), or the
// back (-1) for the facets whose inside can show (sides.py), drawn again culling the
// front. Compiled with CREASES 1 for the facets of compressed skin, it also hands the
// fragment shader the furrows (crease.glsl, fold.glsl) and, for each of their four
// directions, how much a slope along it changes the light: the normal bent by a slope s
// along the surface gradient g of a direction's furrow coordinate turns towards -s g, so
// the key and fill light's diffuse share changes by about -s (L . g) (to first order;
// the per-pixel offline shader bends the normal exactly). The eyes keep their per-pixel
// shader; pores need pixels and are left to the offline renders.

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
out vec4 v_response;   // per furrow direction: weight times the relative change of light per slope
out vec4 v_along;

void main() {
    vec4 eye = u_view * vec4(in_position, 1.0);
    vec3 n = float(SIDE) * normalize(mat3(u_view) * in_normal);
    vec3 v = u_perspective == 1 ? normalize(-eye.xyz) : vec3(0.0, 0.0, 1.0);
    v_color = encoded(skin_color(tinted_albedo(in_albedo, in_surface), n, v, in_skin));
    v_along = crease_along(in_rest);
    v_response = vec4(0.0);
#if CREASES == 1
    vec4 weights = fold_weights(in_crease);
    if (weights != vec4(0.0)) {
        float key = dot(n, u_key_dir), fill = dot(n, u_fill_dir);
        float share = 0.72 * max(key, 0.0) + 0.2 * max(fill, 0.0) + 0.3;
        vec3 light = 0.72 * step(0.0, key) * u_key_dir + 0.2 * step(0.0, fill) * u_fill_dir;
        vec3 tangent_light = light - dot(light, n) * n;
        // the rest-frame directions of the four furrow coordinates (crease_along), in eye
        // space: their gradients over the surface, per furrow spacing
        vec3 x = mat3(u_view) * vec3(1.0, 0.0, 0.0), y = mat3(u_view) * vec3(0.0, 1.0, 0.0);
        vec4 along_light = vec4(dot(tangent_light, x), R * dot(tangent_light, x + y),
                                dot(tangent_light, y), R * dot(tangent_light, y - x)) / u_crease_spacing;
        // the ratio acts on encoded colour: about right for the small changes a fold makes
        v_response = weights * along_light / (2.2 * share);
    }
#endif
    gl_Position = u_proj * eye;
}

#version 330
// The natural look's live tier: the skin lit per vertex (skin_light.glsl) and tone-mapped
// there, so the fragment shader is as cheap as the faces look's Gouraud shading. Drawn
// with back faces culled, it lights the side u_side of each vertex: the front (1), or the
// back (-1) for the facets whose inside can show (sides.py), drawn again culling the
// front by the same program (a uniform, not a second program: llvmpipe pays more for
// switching programs between draws than for that pass's facets). Compiled with CREASES 1 for the facets of compressed skin, it also hands the
// furrows (crease.glsl, fold.glsl) to the fragment shader, with what it needs to turn the
// furrows' height change from pixel to pixel into a change of light without rebuilding
// the surface there: the tangent-plane vectors dual to a pixel's step across and up the
// image (so that the height's surface gradient is dh/dx d1 + dh/dy d2), taken on the
// vertex's tangent plane, as the key and fill light see them and as lengths. The eyes
// keep their per-pixel shader; pores need pixels and are left to the offline renders.

#include "crease.glsl"
#include "fold.glsl"
#include "lighting.glsl"
#include "skin_light.glsl"
#include "tint.glsl"

uniform mat4 u_proj;
uniform int u_perspective;
uniform float u_pixel;        // eye-space size of a pixel at unit depth (or everywhere, ortho)
uniform float u_side;         // 1 the front, -1 the back

in vec3 in_position;
in vec3 in_normal;
in vec3 in_albedo;
in vec4 in_skin;
in vec3 in_surface;
in vec3 in_crease;
in vec3 in_rest;

out vec4 v_color;
out vec4 v_crease;
out vec4 v_along;
out vec3 v_light_steps;   // key and fill light's change per unit of dh/dx and dh/dy over their share; unbent share
out vec3 v_metric;        // d1.d1, d1.d2, d2.d2

void main() {
    vec4 eye = u_view * vec4(in_position, 1.0);
    vec3 n = u_side * normalize(mat3(u_view) * in_normal);
    vec3 v = u_perspective == 1 ? normalize(-eye.xyz) : vec3(0.0, 0.0, 1.0);
    v_color = encoded(skin_color(tinted_albedo(in_albedo, in_surface), n, v, in_skin));
    v_crease = fold_weights(in_crease);
    v_along = crease_along(in_rest);
    v_light_steps = vec3(0.0, 0.0, 1.0);
    v_metric = vec3(0.0);
#if CREASES == 1
    if (v_crease != vec4(0.0)) {
        // a pixel's steps across and up the image, on the tangent plane
        float pixel = u_pixel * (u_perspective == 1 ? -eye.z : 1.0);
        float nz = sign(n.z) * max(abs(n.z), 0.05);
        vec3 sx = pixel * vec3(1.0, 0.0, -n.x / nz), sy = pixel * vec3(0.0, 1.0, -n.y / nz);
        float a = dot(sx, sx), b = dot(sx, sy), c = dot(sy, sy);
        float inv = 1.0 / (a * c - b * b);
        vec3 d1 = (c * sx - b * sy) * inv, d2 = (a * sy - b * sx) * inv;
        float key = dot(n, u_key_dir), fill = dot(n, u_fill_dir);
        float direct = 0.72 * max(key, 0.0) + 0.2 * max(fill, 0.0);
        vec3 light = 0.72 * step(0.0, key) * u_key_dir + 0.2 * step(0.0, fill) * u_fill_dir;
        v_light_steps = vec3(dot(light, d1), dot(light, d2), direct) / (direct + 0.3);
        v_metric = vec3(dot(d1, d1), dot(d1, d2), dot(d2, d2));
    }
#endif
    gl_Position = u_proj * eye;
}

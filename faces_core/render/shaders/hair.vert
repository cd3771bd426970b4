#version 330
// Brow and lash strands as ribbons facing the viewer. Each strand point is posed here
// from the skin triangle it rides on (hair.py): the triangle's corners are read from
// this frame's positions (u_positions, one texel per corner), its frame built, and the
// point's stored offset and tangent taken into it. Each point comes twice
// (in_side -1, +1) and is pushed sideways, across the strand and the view, by half its
// width, or by half a pixel at least, with the coverage it lost kept for the alpha.
// With u_soft_edges (the single-sample live frame) each side is pushed half a pixel
// further and hair.frag fades the ribbon's edges by the pixel's share of the strand: a
// box filter of its true edges, so a strand's coverage is kept but its steps go.
// Lit here, per strand point: Kajiya-Kay diffuse and two shifted specular lobes
// (Scheuermann 2004) from the three lights, the environment's light, darker at the root.

#include "lighting.glsl"

uniform mat4 u_view;
uniform mat4 u_proj;
uniform int u_perspective;
uniform float u_pixel;        // eye-space size of a pixel at unit depth (or everywhere, ortho)
uniform float u_min_pixels;
uniform float u_width_scale;  // 2 when only every other strand is drawn (the live tier)
uniform float u_soft_edges;   // 1: a pixel more, edges faded by coverage (hair.frag); 0: hard edges
uniform vec3 u_hair_color;    // linear
uniform vec3 u_lash_color;

uniform sampler2D u_positions;  // this frame's positions of the strands' triangle corners, row by row
uniform int u_positions_width;

in ivec3 in_triangle;         // the skin triangle's corners (texels of u_positions)
in vec3 in_bary;              // the root in it
in vec3 in_offset;            // the point in the triangle's frame (edge, in-plane normal, normal)
in vec3 in_local_tangent;     // the strand's direction there, in the same frame
in vec4 in_strand;            // side (-1, +1), along (0 root .. 1 tip), width, kind (0 brow, 1 lash)

out vec4 v_color;
noperspective out float v_across;   // pixels from the strand's centre line, signed (soft edges)
noperspective out float v_half;     // half the strand's drawn width in pixels (soft edges)

vec3 strand_light(vec3 t, vec3 v, vec3 base) {
    vec3 color = vec3(0.0);
    vec3 dirs[3] = vec3[3](u_key_dir, u_fill_dir, u_rim_dir);
    vec3 cols[3] = vec3[3](u_key_color, u_fill_color, u_rim_color);
    for (int i = 0; i < 3; i++) {
        float tl = dot(t, dirs[i]);
        float diffuse = sqrt(max(1.0 - tl * tl, 0.0));
        vec3 h = normalize(dirs[i] + v);
        // the two lobes, sin(t, h) to the 20th and 80th power, from one pow
        float th = dot(t, h);
        float side = smoothstep(-1.0, 0.0, th);
        float broad = pow(sqrt(max(1.0 - th * th, 0.0)), 20.0);
        float sharp = broad * broad;
        sharp *= sharp;
        color += cols[i] * (base * diffuse * 0.6 + vec3(0.02 * side * sharp) + base * 0.6 * side * broad);
    }
    return color + base * sh_irradiance(normalize(cross(t, cross(v, t)) + 1e-4) * mat3(u_view)) * (0.8 / PI);
}

vec3 vertex_position(int i) {
    return texelFetch(u_positions, ivec2(i % u_positions_width, i / u_positions_width), 0).xyz;
}

void main() {
    vec3 a = vertex_position(in_triangle.x);
    vec3 b = vertex_position(in_triangle.y);
    vec3 c = vertex_position(in_triangle.z);
    vec3 e1 = normalize(b - a);
    vec3 nrm = normalize(cross(b - a, c - a));
    mat3 frame = mat3(e1, cross(nrm, e1), nrm);
    vec3 position = in_bary.x * a + in_bary.y * b + in_bary.z * c + frame * in_offset;
    vec4 eye = u_view * vec4(position, 1.0);
    vec3 t = normalize(mat3(u_view) * (frame * in_local_tangent));
    vec3 view = u_perspective == 1 ? normalize(-eye.xyz) : vec3(0.0, 0.0, 1.0);
    vec3 across = cross(t, view);
    float len = length(across);
    across = len > 1e-5 ? across / len : vec3(1.0, 0.0, 0.0);
    float pixel = u_pixel * (u_perspective == 1 ? -eye.z : 1.0);
    float width = in_strand.z * u_width_scale * mix(1.0, 0.35, in_strand.y);
    float drawn = max(width, u_min_pixels * pixel);
    float pushed = drawn + u_soft_edges * pixel;
    eye.xyz += across * (0.5 * pushed * in_strand.x);
    v_across = 0.5 * pushed / pixel * in_strand.x;
    v_half = 0.5 * drawn / pixel;
    eye.xyz += view * mix(0.0008, 0.004, in_strand.w);   // in front of the skin it grows from (lashes: of the lid's bulge)
    vec3 base = mix(u_hair_color, u_lash_color, in_strand.w) * mix(0.55, 1.0, in_strand.y);
    float alpha = clamp(width / drawn * mix(1.0, 0.4, in_strand.y * in_strand.y), 0.0, 1.0);
    v_color = vec4(tone_map(strand_light(t, view, base)), alpha);
    gl_Position = u_proj * eye;
}

#version 330
// Brow and lash strands as ribbons facing the viewer: each strand point comes twice
// (in_side -1, +1) and is pushed sideways, across the strand and the view, by half its
// width, or by half a pixel at least, with the coverage it lost kept for the alpha.

uniform mat4 u_view;
uniform mat4 u_proj;
uniform int u_perspective;
uniform float u_pixel;        // eye-space size of a pixel at unit depth (or everywhere, ortho)
uniform float u_min_pixels;

in vec3 in_position;
in vec3 in_tangent;
in vec4 in_strand;            // side (-1, +1), along (0 root .. 1 tip), width, kind (0 brow, 1 lash)

out vec3 v_tangent;
out vec3 v_eye_pos;
out float v_along;
out float v_coverage;
out float v_kind;

void main() {
    vec4 eye = u_view * vec4(in_position, 1.0);
    vec3 t = normalize(mat3(u_view) * in_tangent);
    vec3 view = u_perspective == 1 ? normalize(-eye.xyz) : vec3(0.0, 0.0, 1.0);
    vec3 across = cross(t, view);
    float len = length(across);
    across = len > 1e-5 ? across / len : vec3(1.0, 0.0, 0.0);
    float pixel = u_pixel * (u_perspective == 1 ? -eye.z : 1.0);
    float taper = mix(1.0, 0.35, in_strand.y);
    float width = in_strand.z * taper;
    float drawn = max(width, u_min_pixels * pixel);
    v_coverage = width / drawn;
    eye.xyz += across * (0.5 * drawn * in_strand.x);
    eye.xyz += view * 0.0008;   // just in front of the skin it grows from
    v_tangent = t;
    v_eye_pos = eye.xyz;
    v_along = in_strand.y;
    v_kind = in_strand.w;
    gl_Position = u_proj * eye;
}

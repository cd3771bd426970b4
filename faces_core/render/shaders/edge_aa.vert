#version 330
// The anti-aliasing pass restricted to the pixels along the face's outline: its
// silhouette and open edges (and the lip border), drawn as lines, nudged by u_nudge
// (clip space, a pixel) so the band they cover is a few pixels wide.

uniform mat4 u_view;
uniform mat4 u_proj;
uniform vec2 u_nudge;

in vec3 in_position;

void main() {
    vec4 clip = u_proj * (u_view * vec4(in_position, 1.0));
    gl_Position = clip + vec4(u_nudge * clip.w, 0.0, 0.0);
}

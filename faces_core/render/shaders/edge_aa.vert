#version 330
// The anti-aliasing pass restricted to the pixels along the face's outline: its
// silhouette, open and material edges, drawn as wide lines, a little towards the viewer
// so that the depth test keeps the visible ones.

uniform mat4 u_view;
uniform mat4 u_proj;

in vec3 in_position;

void main() {
    vec4 clip = u_proj * (u_view * vec4(in_position, 1.0));
    gl_Position = clip - vec4(0.0, 0.0, 0.004 * clip.w, 0.0);
}

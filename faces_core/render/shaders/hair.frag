#version 330
// Hair strands: the colour and coverage hair.vert found; with soft edges, the share of
// this pixel (one pixel wide, across the strand) that the strand's true width covers.
uniform float u_soft_edges;
in vec4 v_color;
noperspective in float v_across;
noperspective in float v_half;
out vec4 f_color;

void main() {
    float a = abs(v_across);
    float covered = u_soft_edges > 0.5 ? clamp(min(v_half, a + 0.5) - max(-v_half, a - 0.5), 0.0, 1.0) : 1.0;
    f_color = vec4(v_color.rgb, v_color.a * covered);
}

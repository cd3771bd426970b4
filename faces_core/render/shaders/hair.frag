#version 330
// Hair strands: the colour and coverage hair.vert found.
in vec4 v_color;
out vec4 f_color;

void main() {
    f_color = v_color;
}

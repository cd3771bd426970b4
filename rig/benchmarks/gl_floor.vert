#version 330
// Every vertex's position read and captured by transform feedback, nothing else: the
// least any vertex-shader pass over the vertices costs.
in vec3 position;
out vec3 moved;
uniform float scale;

void main() {
    moved = position * scale;
}

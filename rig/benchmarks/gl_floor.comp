#version 430
// Every vertex's position read and written back, nothing else: the least any compute
// pass over the vertices costs (a GPU muscle stage would do its pulls in between).
layout(local_size_x = 64) in;
layout(std430, binding = 0) buffer Positions { vec4 positions[]; };
uniform int vertex_count;
uniform float scale;

void main() {
    uint v = gl_GlobalInvocationID.x;
    if (v >= uint(vertex_count)) return;
    positions[v].xyz *= scale;
}

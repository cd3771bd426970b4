#version 330
// The live tier's skin: the colour skin_vertex.vert lit, on the side being drawn. On
// compressed skin (CREASES 1) the furrows' slopes (fold.glsl) scale it by how much they
// turn the skin to or from the key and fill lights (skin_vertex.vert).

#include "crease.glsl"
#include "fold.glsl"

in vec4 v_color;
in vec4 v_response;
in vec4 v_along;
out vec4 f_color;

void main() {
    vec4 color = v_color;
#if CREASES == 1
    if (v_response != vec4(0.0)) {
        color.rgb *= max(1.0 - dot(v_response, fold_slopes(v_along)), 0.2);
    }
#endif
    f_color = color;
}

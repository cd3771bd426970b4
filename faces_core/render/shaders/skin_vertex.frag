#version 330
// The live tier's skin: the colour skin_vertex.vert lit, on the side being drawn.
// On compressed skin (CREASES 1) the furrows (fold.glsl) bend the normal here, and the
// colour is scaled by how that changes the key and fill light's diffuse share.

#include "crease.glsl"
#include "fold.glsl"

in vec4 v_color;
in vec4 v_crease;
in vec4 v_along;
in vec3 v_light_steps;
in vec3 v_metric;
out vec4 f_color;

void main() {
    vec4 color = v_color;
#if CREASES == 1
    float height = fold_height(v_crease, v_along);
    if (height != 0.0) {
        // the normal bent by the height's surface gradient g = dh/dx d1 + dh/dy d2 is
        // (n - g) / |n - g|: the key and fill light's share changes by -L.g, then scales
        vec2 dh = vec2(dFdx(height), dFdy(height));
        float g2 = dh.x * dh.x * v_metric.x + 2.0 * dh.x * dh.y * v_metric.y + dh.y * dh.y * v_metric.z;
        float bent = max(v_light_steps.z - dot(v_light_steps.xy, dh), 0.0) * inversesqrt(1.0 + g2);
        // the ratio acts on encoded colour: about right for the small changes a fold makes
        color.rgb *= pow(bent + 1.0 - v_light_steps.z, 1.0 / 2.2);
    }
#endif
    f_color = color;
}

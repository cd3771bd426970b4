#version 330
// The live tier's skin: the colour skin_vertex.vert lit, on the side being drawn.
// On compressed skin (CREASES 1) the furrows (fold.glsl) bend the normal here, and the
// colour is scaled by how that changes the key and fill light's diffuse share.

#include "crease.glsl"
#include "fold.glsl"

uniform vec3 u_key_dir;
uniform vec3 u_fill_dir;

in vec4 v_color;
in vec3 v_eye_pos;
in vec3 v_normal;
in vec4 v_crease;
in vec4 v_along;
out vec4 f_color;

float light_share(vec3 n) {
    return 0.72 * max(dot(n, u_key_dir), 0.0) + 0.2 * max(dot(n, u_fill_dir), 0.0) + 0.3;
}

void main() {
    vec4 color = v_color;
#if CREASES == 1
    float height = fold_height(v_crease, v_along);
    if (height != 0.0) {
        vec3 n = normalize(v_normal);
        vec3 dpdx = dFdx(v_eye_pos), dpdy = dFdy(v_eye_pos);
        vec3 r1 = cross(dpdy, n), r2 = cross(n, dpdx);
        float det = dot(dpdx, r1);
        vec3 bent = normalize(abs(det) * n - sign(det) * (dFdx(height) * r1 + dFdy(height) * r2));
        // the ratio acts on encoded colour: about right for the small changes a fold makes
        color.rgb *= pow(light_share(bent) / light_share(n), 1.0 / 2.2);
    }
#endif
    f_color = color;
}

#version 330
#include "crease.glsl"
#include "fold.glsl"
#include "tint.glsl"
// The natural look's surfaces (skin and eyes): positions and normals to eye space, the
// per-vertex albedo (regions blended, linear) with the frame's blush and pallor, and the
// data the fragment shaders need: occlusion, roughness, the wet lid margin, the rest
// position for solid noise and the furrows, and where an eye vertex lies on its eye.

uniform mat4 u_view;
uniform mat4 u_proj;

in vec3 in_position;
in vec3 in_normal;
in vec3 in_albedo;            // linear
in vec4 in_skin;              // occlusion, roughness, wet margin, skin (0/1)
in vec3 in_surface;           // blush weight, skin, cornea
in vec4 in_eye;               // direction on the eye (eye frame), 1 on an eye
in vec3 in_crease;
in vec3 in_rest;

#ifdef LID_SHADOW
// The eye program: the lids' shadow on the eyeball, from where the lid margins are this
// frame (so it follows a blink), most under the upper lid, which the light comes over.
// With LID_SPLIT the points come sorted by x, those of the eye on the -x side first
// (u_*_split of them): a vertex looks only at its own eye's lids.
#define LID_POINTS 96
uniform vec3 u_upper_lid[LID_POINTS];
uniform vec3 u_lower_lid[LID_POINTS];
uniform int u_upper_count;
uniform int u_lower_count;
#ifdef LID_SPLIT
uniform int u_upper_split;
uniform int u_lower_split;
uniform float u_eye_split_x;   // between the eyes
#endif

float nearest(vec3 p, int lower) {
    float d2 = 1e9;
    int first = 0;
    int count = lower == 1 ? u_lower_count : u_upper_count;
#ifdef LID_SPLIT
    int split = lower == 1 ? u_lower_split : u_upper_split;
    if (p.x < u_eye_split_x) {
        count = split;
    } else {
        first = split;
    }
#endif
    for (int i = first; i < count; i++) {
        vec3 d = p - (lower == 1 ? u_lower_lid[i] : u_upper_lid[i]);
        d2 = min(d2, dot(d, d));
    }
    return sqrt(d2);
}
#endif

out vec3 v_eye_pos;
out vec3 v_normal;
out vec3 v_albedo;
out vec4 v_skin;
out vec4 v_eye;
out vec3 v_rest;
out vec4 v_crease;
out vec4 v_along;

void main() {
    vec4 eye = u_view * vec4(in_position, 1.0);
    v_albedo = tinted_albedo(in_albedo, in_surface);
    v_eye_pos = eye.xyz;
    v_normal = mat3(u_view) * in_normal;
    v_skin = in_skin;
    v_eye = in_eye;
#ifdef LID_SHADOW
    float upper = nearest(in_position, 0) / 0.012;
    float lower = nearest(in_position, 1) / 0.006;
    v_eye.w = clamp(1.0 - 0.6 * exp(-upper * upper) - 0.3 * exp(-lower * lower), 0.15, 1.0);
#endif
    v_rest = in_rest;
    v_crease = fold_weights(in_crease);
    v_along = crease_along(in_rest);
    gl_Position = u_proj * eye;
}

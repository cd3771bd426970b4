#version 330
// Post-process anti-aliasing in the manner of FXAA (Lottes): where the luma (kept in
// alpha) has an edge, blend along it with two taps on the filtered image.
// Run over the whole screen, or only over the pixels along the outline (edge_aa.vert).
// The centre and the four lumas are fetched unfiltered (they sit on texel centres, and
// a fetch is much cheaper than a filtered read on a software rasteriser).

uniform sampler2D u_image;
uniform vec2 u_texel;          // 1 / size

out vec4 f_color;

const float REDUCE_MIN = 1.0 / 128.0;
const float REDUCE_MUL = 1.0 / 8.0;
const float SPAN_MAX = 8.0;

void main() {
    vec2 v_uv = gl_FragCoord.xy * u_texel;
    ivec2 p = ivec2(gl_FragCoord.xy);
    ivec2 last = textureSize(u_image, 0) - 1;
    vec4 m = texelFetch(u_image, p, 0);
    float nw = texelFetch(u_image, clamp(p + ivec2(-1, -1), ivec2(0), last), 0).a;
    float ne = texelFetch(u_image, clamp(p + ivec2(1, -1), ivec2(0), last), 0).a;
    float sw = texelFetch(u_image, clamp(p + ivec2(-1, 1), ivec2(0), last), 0).a;
    float se = texelFetch(u_image, clamp(p + ivec2(1, 1), ivec2(0), last), 0).a;
    float lo = min(m.a, min(min(nw, ne), min(sw, se)));
    float hi = max(m.a, max(max(nw, ne), max(sw, se)));
    if (hi - lo < max(0.0312, hi * 0.125)) {
        f_color = vec4(m.rgb, 1.0);
        return;
    }
    vec2 dir = vec2(-((nw + ne) - (sw + se)), (nw + sw) - (ne + se));
    float reduce = max((nw + ne + sw + se) * 0.25 * REDUCE_MUL, REDUCE_MIN);
    float scale = 1.0 / (min(abs(dir.x), abs(dir.y)) + reduce);
    dir = clamp(dir * scale, -SPAN_MAX, SPAN_MAX) * u_texel;
    // two taps along the edge (FXAA's first stage; the outline's steps are short)
    vec3 a = 0.5 * (texture(u_image, v_uv - dir * (1.0 / 6.0)).rgb + texture(u_image, v_uv + dir * (1.0 / 6.0)).rgb);
    f_color = vec4(a, 1.0);
}

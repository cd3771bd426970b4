#version 330
// Post-process anti-aliasing in the manner of FXAA 3.11's quality path (Lottes): where
// the luma (kept in alpha) has an edge, find the edge's direction, walk along it both
// ways to the ends of its step, and move the sample across the edge by how far this
// pixel is from the nearer end, so a long shallow step becomes a ramp of coverage.
// Run over the whole screen, or only over the pixels along the outline (edge_aa.vert).
// The centre and the four lumas are fetched unfiltered (they sit on texel centres, and
// a fetch is much cheaper than a filtered read on a software rasteriser).

uniform sampler2D u_image;
uniform vec2 u_texel;          // 1 / size

out vec4 f_color;

const float EDGE_MIN = 0.0312;     // luma contrast below which nothing is done
const float EDGE_REL = 0.125;      // ... or below this share of the brightest neighbour
const float SUBPIX = 0.75;         // how much one-pixel features are softened
// how far each step of the walk along the edge goes: the full walk reaches 24 px; the
// short one takes the first SHORT_WALK steps of 1, 2, 4, 8... px (natural.py's
// LIVE_WALK_STEPS: 3, reaching 7 px)
#ifndef SHORT_WALK
const int STEPS = 6;
const float STEP[STEPS] = float[](1.0, 1.5, 2.0, 4.0, 8.0, 8.0);
#else
const int STEPS = SHORT_WALK;
const float STEP[6] = float[](1.0, 2.0, 4.0, 8.0, 8.0, 8.0);
#endif

float luma(vec2 uv) { return texture(u_image, uv).a; }
#define LUMA_AT(dx, dy) texelFetch(u_image, clamp(p + ivec2(dx, dy), ivec2(0), last), 0).a

void main() {
    vec2 uv = gl_FragCoord.xy * u_texel;
    ivec2 p = ivec2(gl_FragCoord.xy);
    ivec2 last = textureSize(u_image, 0) - 1;
    vec4 m = texelFetch(u_image, p, 0);
    float lm = m.a;
    float ln = LUMA_AT(0, 1), ls = LUMA_AT(0, -1);
    float le = LUMA_AT(1, 0), lw = LUMA_AT(-1, 0);
    float hi = max(max(max(ln, ls), max(le, lw)), lm);
    float lo = min(min(min(ln, ls), min(le, lw)), lm);
    float range = hi - lo;
    if (range < max(EDGE_MIN, hi * EDGE_REL)) {
        f_color = vec4(m.rgb, 1.0);
        return;
    }
    float lnw = LUMA_AT(-1, 1), lne = LUMA_AT(1, 1);
    float lsw = LUMA_AT(-1, -1), lse = LUMA_AT(1, -1);
    // a horizontal edge (luma changing across rows) or a vertical one
    float across_rows = abs(lnw - 2.0 * lw + lsw) + 2.0 * abs(ln - 2.0 * lm + ls) + abs(lne - 2.0 * le + lse);
    float across_cols = abs(lnw - 2.0 * ln + lne) + 2.0 * abs(lw - 2.0 * lm + le) + abs(lsw - 2.0 * ls + lse);
    bool horizontal = across_rows >= across_cols;
    float l1 = horizontal ? ls : lw;     // the neighbours across the edge
    float l2 = horizontal ? ln : le;
    float g1 = l1 - lm, g2 = l2 - lm;
    bool first = abs(g1) >= abs(g2);     // the steeper side is the edge's other side
    float gradient = max(abs(g1), abs(g2));
    float step_across = horizontal ? u_texel.y : u_texel.x;
    float pair = 0.5 * (lm + (first ? l1 : l2));
    if (first) step_across = -step_across;
    // walk along the edge, half a pixel across it, until the pair's mean luma changes
    vec2 along = horizontal ? vec2(u_texel.x, 0.0) : vec2(0.0, u_texel.y);
    vec2 start = uv + (horizontal ? vec2(0.0, 0.5 * step_across) : vec2(0.5 * step_across, 0.0));
    vec2 pos_n = start - along, pos_p = start + along;
    float end_n = luma(pos_n) - pair, end_p = luma(pos_p) - pair;
    float threshold = 0.25 * gradient;
    bool done_n = abs(end_n) >= threshold, done_p = abs(end_p) >= threshold;
    for (int i = 1; i < STEPS && !(done_n && done_p); ++i) {
        if (!done_n) { pos_n -= along * STEP[i]; end_n = luma(pos_n) - pair; done_n = abs(end_n) >= threshold; }
        if (!done_p) { pos_p += along * STEP[i]; end_p = luma(pos_p) - pair; done_p = abs(end_p) >= threshold; }
    }
    float dist_n = horizontal ? uv.x - pos_n.x : uv.y - pos_n.y;
    float dist_p = horizontal ? pos_p.x - uv.x : pos_p.y - uv.y;
    bool centre_below = lm - pair < 0.0;
    bool nearer_n = dist_n < dist_p;
    // only the end where the step turns the way of this pixel moves it
    bool good = nearer_n ? ((end_n < 0.0) != centre_below) : ((end_p < 0.0) != centre_below);
    float offset = good ? 0.5 - min(dist_n, dist_p) / (dist_n + dist_p) : 0.0;
    // one-pixel features (a lash, a pixel of highlight) softened by their contrast
    float mean = (2.0 * (ln + ls + le + lw) + lnw + lne + lsw + lse) / 12.0;
    float sub = clamp(abs(mean - lm) / range, 0.0, 1.0);
    sub = smoothstep(0.0, 1.0, sub);
    offset = max(offset, sub * sub * SUBPIX);
    vec2 moved = uv + (horizontal ? vec2(0.0, offset * step_across) : vec2(offset * step_across, 0.0));
    f_color = vec4(texture(u_image, moved).rgb, 1.0);
}

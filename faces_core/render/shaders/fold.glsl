// Wrinkles as folds: where the engine found the skin compressed, a furrow every crease
// spacing (laid out on the rest shape by crease.glsl's four directions) is a height
// profile; the skin shader bends the normal by its slope, so a wrinkle reads as a fold
// under the light (lit on one bank, shaded on the other) and fades with the compression.
// The albedo is left alone.

uniform float u_fold_depth;   // furrow depth at full compression, head units
uniform float u_fold_width;   // the furrow's width as a share of the spacing

// height of the skin (0 at rest, negative in a furrow); `weights`/`along` as in crease.glsl
float fold_height(vec4 weights, vec4 along) {
#if CREASES == 0
    return 0.0;
#else
    float amount = weights.x + weights.y + weights.z + weights.w;
    if (amount <= 0.0) {
        return 0.0;
    }
    vec4 u = (fract(along + 0.5) - 0.5) / u_fold_width;   // distance from the furrow line
    vec4 valley = exp(-u * u) - 0.18 * exp(-0.25 * u * u); // a narrow valley, soft banks
    return -u_fold_depth * dot(weights, valley);
#endif
}

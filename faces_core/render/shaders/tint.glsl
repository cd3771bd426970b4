// The frame's blush and pallor [thesis 7.5.2] on a linear albedo, as the faces look has them.

uniform float u_blush;
uniform vec3 u_blush_color;
uniform float u_blush_strength;
uniform float u_pallor;
uniform float u_pallor_desaturate;
uniform float u_pallor_lighten;

// surface: blush weight, skin (0/1), cornea
vec3 tinted_albedo(vec3 base, vec3 surface) {
    float blush = clamp(u_blush * u_blush_strength * surface.x, 0.0, 1.0);
    base = mix(base, pow(u_blush_color, vec3(2.2)), blush);
    float grey = dot(base, vec3(0.2126, 0.7152, 0.0722));
    vec3 pale = mix(mix(base, vec3(grey), u_pallor_desaturate), vec3(1.0), u_pallor_lighten);
    return mix(base, pale, u_pallor * surface.y);
}

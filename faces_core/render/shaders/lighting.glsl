// The natural look's light: a three-point studio rig (key, fill, rim), a soft
// environment as nine spherical-harmonic coefficients, GGX specular with Schlick
// Fresnel, the ACES tone curve (Narkowicz's fit) and sRGB encoding.

uniform vec3 u_key_dir;       // eye space, towards the light
uniform vec3 u_key_color;
uniform vec3 u_fill_dir;
uniform vec3 u_fill_color;
uniform vec3 u_rim_dir;
uniform vec3 u_rim_color;
uniform vec3 u_sh[9];         // environment radiance, head coordinates
uniform float u_exposure;

const float PI = 3.14159265;

// irradiance from the environment at head-space normal n (Ramamoorthi & Hanrahan 2001)
vec3 sh_irradiance(vec3 n) {
    const float c1 = 0.429043, c2 = 0.511664, c3 = 0.743125, c4 = 0.886227, c5 = 0.247708;
    return c1 * u_sh[8] * (n.x * n.x - n.y * n.y) + c3 * u_sh[6] * n.z * n.z + c4 * u_sh[0] - c5 * u_sh[6]
         + 2.0 * c1 * (u_sh[4] * n.x * n.y + u_sh[7] * n.x * n.z + u_sh[5] * n.y * n.z)
         + 2.0 * c2 * (u_sh[3] * n.x + u_sh[1] * n.y + u_sh[2] * n.z);
}

// x to the fifth by multiplying (pow is an exp and a log on the software rasteriser)
float pow5(float x) {
    float x2 = x * x;
    return x2 * x2 * x;
}

// GGX specular times N.L for one light (roughness a = perceptual roughness squared)
float ggx_specular(vec3 n, vec3 v, vec3 l, float roughness, float f0) {
    vec3 h = normalize(v + l);
    float nl = max(dot(n, l), 0.0);
    float nv = max(dot(n, v), 1e-3);
    float nh = max(dot(n, h), 0.0);
    float a = roughness * roughness;
    float a2 = a * a;
    float d = nh * nh * (a2 - 1.0) + 1.0;
    float D = a2 / (PI * d * d);
    float vis = 0.5 / (nl * (nv * (1.0 - a) + a) + nv * (nl * (1.0 - a) + a) + 1e-5);
    float f = f0 + (1.0 - f0) * pow5(1.0 - max(dot(v, h), 0.0));
    return D * vis * f * nl;
}

vec3 tone_map(vec3 c) {
    c *= u_exposure * 0.6;
    c = clamp(c * (2.51 * c + 0.03) / (c * (2.43 * c + 0.59) + 0.14), 0.0, 1.0);
    return mix(12.92 * c, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(0.0031308, c));
}

// the colour written out, with its luma in alpha for the anti-aliasing pass
vec4 encoded(vec3 linear) {
    vec3 c = tone_map(linear);
    return vec4(c, dot(c, vec3(0.299, 0.587, 0.114)));
}

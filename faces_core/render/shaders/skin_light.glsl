// The natural look's skin under the studio light (lighting.glsl): wrap-lit diffuse (light
// bleeds further in red, a cheap stand-in for subsurface scattering), GGX specular with
// Fresnel and a roughness per region, the environment's irradiance darkened by the baked
// occlusion and a faint sheen of it at grazing angles. Used per pixel (skin.frag) and per
// vertex (skin_vertex.vert, the live tier).

uniform mat4 u_view;
uniform vec3 u_wrap;
uniform float u_f0;
uniform float u_occlusion;
uniform float u_sheen;        // 1: the skin mirrors the environment faintly at grazing angles

vec3 diffuse_light(vec3 n, vec3 l, vec3 color) {
    float d = dot(n, l);
    return color * max((vec3(d) + u_wrap) / ((1.0 + u_wrap) * (1.0 + u_wrap)), 0.0);
}

// linear colour of skin with albedo `albedo_in`, normal n and view v (eye space);
// skin: occlusion, roughness, wet margin, skin (0/1)
vec3 skin_color(vec3 albedo_in, vec3 n, vec3 v, vec4 skin) {
    float occlusion = mix(1.0, skin.x * skin.x, u_occlusion);
    float roughness = skin.y;
    vec3 albedo = albedo_in;
    // the rim light only grazes the outline, where the surface turns away from the viewer
    float grazing = 1.0 - max(dot(n, v), 0.0);
    vec3 diffuse = diffuse_light(n, u_key_dir, u_key_color) + diffuse_light(n, u_fill_dir, u_fill_color)
                 + diffuse_light(n, u_rim_dir, u_rim_color) * (1.5 * grazing * grazing);
    vec3 ambient = sh_irradiance(n * mat3(u_view)) * (occlusion / PI);
    // occlusion also stands for the light a cavity's walls keep from the direct lights
    vec3 color = albedo * (diffuse * mix(1.0, occlusion, 0.6) + ambient);
    float spec_occlusion = clamp(occlusion * 1.4 - 0.2, 0.0, 1.0);
    float f0 = mix(u_f0, 0.02, skin.z);
    vec3 spec = u_key_color * ggx_specular(n, v, u_key_dir, roughness, f0)
              + u_fill_color * ggx_specular(n, v, u_fill_dir, roughness, f0)
              + u_rim_color * ggx_specular(n, v, u_rim_dir, roughness * 0.8, f0);
    // a faint sheen of the environment at grazing angles
    float fresnel = f0 + (1.0 - f0) * pow5(1.0 - max(dot(n, v), 0.0));
    spec += fresnel * sh_irradiance(reflect(-v, n) * mat3(u_view)) * (0.25 / PI) * (1.0 - roughness) * u_sheen;
    color += spec * spec_occlusion;
    return color;
}

#version 140
// Water lit per pixel. The texture holds per cell the slopes (∂u/∂x, ∂u/∂z) from
// central differences on the CPU (one bilinear fetch here instead of four), so the normal
// varies smoothly between cell centres. Then: the sky reflected by Schlick's Fresnel term
// (strong at grazing angles, about 2 % looking straight down), the water colour under a
// diffuse term, and a Blinn-Phong highlight of the light. Written for llvmpipe's sake, where
// every per-pixel operation shows in the frame time: no pow, no reflect().

uniform sampler2D u_slopes;   // per cell: ∂u/∂x, ∂u/∂z
uniform vec3 u_light_dir;   // unit length
uniform vec3 u_colour;
uniform vec3 u_sky;
uniform float u_shininess;

in vec2 v_uv;
in vec3 v_view;
in vec3 v_half;

out vec4 frag_colour;

void main() {
    vec2 slope = textureLod(u_slopes, v_uv, 0.0).rg;
    vec3 n = normalize(vec3(-slope.x, 1.0, -slope.y));

    vec3 view = v_view;
    float nv = max(dot(n, view), 0.0);
    float m = 1.0 - nv;
    float m2 = m * m;
    float fresnel = 0.02 + 0.98 * m2 * m2 * m;
    // The sky seen in the reflection, brighter towards the horizon: the reflected ray's
    // height is (2·(n·v)·n − v).y.
    float ry = clamp(2.0 * nv * n.y - view.y, 0.0, 1.0);
    vec3 sky = u_sky * (1.15 - 0.45 * ry);
    float diffuse = 0.35 + 0.65 * max(dot(n, u_light_dir), 0.0);
    // Blinn-Phong lobe in Schlick's rational form, x/(s − s·x + x) ≈ x^s, without pow's
    // exp2/log2.
    float nh = max(dot(n, v_half), 0.0);
    float specular = nh / (u_shininess - u_shininess * nh + nh);
    vec3 colour = mix(u_colour * diffuse, sky, fresnel) + vec3(0.8 * specular);
    frag_colour = vec4(min(colour, vec3(1.0)), 1.0);
}

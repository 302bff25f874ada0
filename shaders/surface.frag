// Water lit per pixel. The texture holds per cell the slopes (∂u/∂x, ∂u/∂z) from central
// differences on the CPU (one bilinear fetch here instead of four), so the normal varies
// smoothly between cell centres. Then, mixed by Schlick's Fresnel term (strong at grazing
// angles, about 2 % looking straight down):
// - reflected: the sky along the mirrored ray, the same sky as the background;
// - refracted: the pool seen through the surface. The refracted ray (Snell, water 1.33) is
//   followed to the first face of the pool's box it meets, analytically; that face's tiles are
//   dimmed by the light lost over the path (Beer–Lambert, 1/e per u_clarity metres) towards the
//   deep-water colour. Without a pool the water is its deep colour under a diffuse term.
// and a Blinn-Phong highlight of the sun. Written for llvmpipe's sake, where every per-pixel
// operation shows in the frame time: no pow, no reflect(), no refract().

//
// Everything but the slopes is fixed for a render, so the program is compiled for each render
// with these values as constants (`BAKED`; `surface.rs`): llvmpipe loads a uniform anew for
// every 8 pixels, and this shader's ~30 uniform scalars took a third of its time (water draw,
// surface-rain at 1280×720: 14–15 ms median with uniforms, 8.8–9.7 ms baked).

// Baked in, besides the sky's and the tiles' values (scenery.glsl):
//   vec3 u_colour      deep water
//   float u_shininess
//   float u_has_pool   1 with a pool, 0 without
//   vec3 u_box_lo      pool inside: smallest x, bottom y, smallest z
//   vec3 u_box_hi      largest x, (unused), largest z
//   float u_clarity

uniform sampler2D u_slopes;   // per cell: ∂u/∂x, ∂u/∂z

in vec2 v_uv;
in vec3 v_world;
in vec3 v_view;

out vec4 frag_colour;

// The pool seen along the refracted ray t (unit, pointing down) from the surface point p.
vec3 pool(vec3 p, vec3 t) {
    // Distances to the bottom and to the wall ahead along x and along z; the nearest is hit.
    float sb = (u_box_lo.y - p.y) / min(t.y, -1e-4);
    float sx = ((t.x > 0.0 ? u_box_hi.x : u_box_lo.x) - p.x) / t.x;
    float sz = ((t.z > 0.0 ? u_box_hi.z : u_box_lo.z) - p.z) / t.z;
    float s = max(min(sb, min(sx, sz)), 0.0);
    vec3 hit = p + s * t;
    vec2 uv = s == sb ? hit.xz : (s == sx ? hit.zy : hit.xy);
    vec3 lit = tiles(uv) * (0.55 + 0.45 * u_sun.y);
    // Light crosses the water down to the hit and back up: the two paths are about the depth
    // of the hit below the surface and the slant s.
    float keep = exp2(-1.4427 * (s + (p.y - hit.y)) / u_clarity);
    return mix(u_colour, lit, keep);
}

void main() {
    vec2 slope = textureLod(u_slopes, v_uv, 0.0).rg;
    vec3 n = normalize(vec3(-slope.x, 1.0, -slope.y));
    vec3 v = normalize(v_view);
    float nv = max(dot(n, v), 0.0);
    float m = 1.0 - nv;
    float m2 = m * m;
    float fresnel = 0.02 + 0.98 * m2 * m2 * m;
    vec3 reflected = sky(2.0 * nv * n - v);
    vec3 below;
    if (u_has_pool > 0.5) {
        // Snell's law for the ray from the eye into water (η = 1/1.33).
        const float eta = 0.75188;
        float k = 1.0 - eta * eta * (1.0 - nv * nv);
        vec3 t = (eta * nv - sqrt(k)) * n - eta * v;
        below = pool(v_world, t);
    } else {
        below = u_colour * (0.35 + 0.65 * max(dot(n, u_sun), 0.0));
    }
    // Blinn-Phong lobe in Schlick's rational form, x/(s − s·x + x) ≈ x^s, without pow's
    // exp2/log2.
    float nh = max(dot(n, normalize(u_sun + v)), 0.0);
    float specular = nh / (u_shininess - u_shininess * nh + nh);
    vec3 colour = mix(below, reflected, fresnel) + vec3(0.8 * specular);
    frag_colour = vec4(min(colour, vec3(1.0)), 1.0);
}

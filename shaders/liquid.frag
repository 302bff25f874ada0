#version 140
// The liquid body: the particles' density field (built on the CPU, one texel per cell)
// thresholded into a surface with an anti-aliased edge, shaded as water seen through a tank's
// glass. Its parts, each cheap on llvmpipe (one texture fetch, no loops, no pow):
// - the edge: coverage is the field's distance past the threshold in pixels, from fwidth, so
//   it is one pixel wide at any size and moves smoothly as the field does;
// - the tint: Beer–Lambert absorption over the depth below the free surface straight above
//   (a channel of the field), from the shallow colour to the deep one (d / (d + depth): half
//   way at the absorption depth);
// - the rim: within an edge width of the surface, where it faces up (the gradient points
//   down), a highlight: the free surface catching the sky;
// - refraction-like darkening: where the edge faces sideways or down the surface bends the
//   light behind it away from the eye, so it shows darker.

uniform sampler2D u_field;  // r: density (1 in full fluid), g, b: its gradient (per metre), a: depth (m)
uniform vec4 u_domain;      // the box the field covers
uniform float u_threshold;
uniform vec3 u_colour;
uniform vec3 u_deep;
uniform vec3 u_rim;
uniform float u_depth;      // absorption depth, metres
uniform float u_edge;       // width of the rim, metres

in vec2 v_world;

out vec4 frag_colour;

void main() {
    vec2 uv = (v_world - u_domain.xy) / (u_domain.zw - u_domain.xy);
    vec4 t = textureLod(u_field, uv, 0.0);
    float f = t.r;
    float cover = clamp((f - u_threshold) / max(fwidth(f), 1e-4) + 0.5, 0.0, 1.0);
    if (cover <= 0.0) {
        discard;
    }
    // Edge widths inside the surface, to first order in the field: (f − threshold) / |∇f|.
    float g = length(t.gb);
    float edge = max(u_edge, 1.5 * fwidth(v_world.x));
    float x = max(f - u_threshold, 0.0) / max(g * edge, 1e-6);
    // Rational falloffs instead of exp (llvmpipe evaluates exp as a polynomial per pixel).
    float near = 1.0 / (1.0 + x * x);
    // Which way the surface faces: 1 for up (a free surface under the sky), 0 for down.
    float up = clamp(0.5 - 0.5 * t.b / max(g, 1e-6), 0.0, 1.0);
    vec3 c = mix(u_colour, u_deep, t.a / (t.a + u_depth));
    c *= 1.0 - 0.55 * near * (1.0 - up);
    c = mix(c, u_rim, 0.85 * near * near * up * up);
    frag_colour = vec4(c, cover);
}

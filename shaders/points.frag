#version 140
// A soft round disc: full opacity in the middle, fading to nothing at the rim, so sprites read as
// droplets rather than squares and their edges are anti-aliased at any size.

in vec4 v_colour;
out vec4 frag_colour;

void main() {
    vec2 d = gl_PointCoord * 2.0 - 1.0;
    float r2 = dot(d, d);
    if (r2 > 1.0) {
        discard;
    }
    float alpha = v_colour.a * (1.0 - smoothstep(0.35, 1.0, r2));
    // A faint highlight towards the upper left makes a disc look like a drop.
    float highlight = 0.25 * (1.0 - smoothstep(0.0, 0.35, dot(d + vec2(0.35, 0.35), d + vec2(0.35, 0.35))));
    frag_colour = vec4(min(v_colour.rgb + highlight, vec3(1.0)), alpha);
}

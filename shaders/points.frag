#version 140
// A soft round disc: full opacity in the middle, fading to nothing at the rim, so sprites read as
// droplets rather than squares and their edges are anti-aliased at any size. (MSAA cannot do that
// for a disc cut out by discard: the shader runs once per pixel.)
//
// The disc is placed from gl_FragCoord and the centre the vertex shader computed, not from
// gl_PointCoord: with a multisampled target Mesa's llvmpipe (22.3) offsets gl_PointCoord by half
// a pixel, which moved every sprite by (-0.5, -0.5) px; gl_FragCoord is the pixel centre on every
// driver. d is in the sprite's own frame, x right, y down, like gl_PointCoord.

in vec4 v_colour;
flat in vec2 v_centre;
flat in float v_radius;

out vec4 frag_colour;

void main() {
    vec2 d = (gl_FragCoord.xy - v_centre) / v_radius;
    d.y = -d.y;
    float r2 = dot(d, d);
    if (r2 > 1.0) {
        discard;
    }
    float alpha = v_colour.a * (1.0 - smoothstep(0.35, 1.0, r2));
    // A faint highlight towards the upper left makes a disc look like a drop.
    vec2 h = d + vec2(0.35, 0.35);
    float highlight = 0.25 * (1.0 - smoothstep(0.0, 0.35, dot(h, h)));
    frag_colour = vec4(min(v_colour.rgb + highlight, vec3(1.0)), alpha);
}

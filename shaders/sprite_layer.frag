#version 140
// The sprite layer's own pixel: the layer is the frame's size and bottom row first, so a pixel's
// window position is its texel, with no filtering. Premultiplied, blended ONE, ONE_MINUS_SRC_ALPHA.

uniform sampler2D u_layer;

out vec4 frag_colour;

void main() {
    frag_colour = texelFetch(u_layer, ivec2(gl_FragCoord.xy), 0);
}

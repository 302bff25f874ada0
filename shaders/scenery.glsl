#version 140
// The sky as seen along a unit direction: shared by the background and the water's reflection,
// so the water reflects exactly the sky behind it. A gradient by elevation (zenith above,
// horizon at eye level, the far ground below with a short blend so the horizon is not a hard
// line) and a glow round the sun. Cheap on purpose: it runs for every pixel of the frame.

// A program specialised to one render (`Program::specialised`) has these as constants.
#ifndef BAKED
uniform vec3 u_zenith;
uniform vec3 u_horizon;
uniform vec3 u_ground;
uniform vec3 u_sun;   // unit, towards the sun
#endif

vec3 sky(vec3 d) {
    float up = d.y;
    vec3 c = up >= 0.0
        ? mix(u_horizon, u_zenith, up * (2.0 - up))
        : mix(u_horizon, u_ground, min(-up * 12.0, 1.0));
    // A soft halo (Schlick's x/(k − k·x + x) ≈ x^k without pow) and a brighter core.
    float s = max(dot(d, u_sun), 0.0);
    float halo = s / (24.0 - 24.0 * s + s);
    float core = s / (900.0 - 900.0 * s + s);
    return c + vec3(1.0, 0.95, 0.85) * (0.35 * halo + 0.9 * core);
}

// The pool's tiles at a point of a face, in metres along that face: tile colour with grout
// lines between. Where a tile covers only a few pixels the lines would alias into moiré, so
// they fade to the tiles' mean colour as the pixel footprint (fwidth) grows.
#ifndef BAKED
uniform vec3 u_tile_colour;
uniform vec3 u_grout;
uniform float u_tile;   // side of a tile, m
#endif

vec3 tiles(vec2 uv) {
    vec2 t = uv / u_tile;
    vec2 g = abs(fract(t) - 0.5);
    vec2 fw = min(fwidth(t), vec2(0.5));
    vec2 line = smoothstep(0.46 - fw, 0.46 + fw, g);
    float l = max(line.x, line.y);
    float blur = clamp(4.0 * max(fw.x, fw.y) - 1.0, 0.0, 1.0);
    return mix(u_tile_colour, u_grout, mix(l, 0.15, blur));
}

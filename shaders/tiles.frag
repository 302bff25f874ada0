// The pool's walls above the water: tiles lit by the sun with a floor of light from the sky.

in vec3 v_world;
flat in vec3 v_normal;

out vec4 frag_colour;

void main() {
    vec3 n = v_normal;
    // The tiles run along the face: (z, y) on an x-facing wall, (x, y) on a z-facing one.
    vec2 uv = abs(n.x) > 0.5 ? v_world.zy : v_world.xy;
    float light = 0.5 + 0.5 * max(dot(n, u_sun), 0.0);
    frag_colour = vec4(min(tiles(uv) * light, vec3(1.0)), 1.0);
}

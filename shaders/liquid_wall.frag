#version 140
// The tank's walls: solid, lit from inside the tank, so they read as thick glass-and-steel
// sides rather than a row of dots. A one-pixel lip where a wall meets the box catches the
// light; deeper into the wall it darkens.

uniform vec4 u_domain;      // the box the walls enclose
uniform vec3 u_wall;
uniform float u_thickness;  // metres

in vec2 v_world;

out vec4 frag_colour;

void main() {
    // Distance outside the box, metres (the walls lie outside it).
    vec2 out2 = max(u_domain.xy - v_world, v_world - u_domain.zw);
    float d = max(max(out2.x, out2.y), 0.0);
    float px = fwidth(v_world.x);
    float lip = 1.0 - smoothstep(0.5 * px, 1.5 * px, d);
    vec3 c = u_wall * (1.1 - 0.35 * clamp(d / u_thickness, 0.0, 1.0));
    c = mix(c, min(u_wall * 1.8, vec3(1.0)), lip);
    frag_colour = vec4(c, 1.0);
}

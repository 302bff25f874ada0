#version 140
// Rectangles in the z = 0 plane, one per instance, their corners made from gl_VertexID (a
// triangle strip of four, no vertex attributes): the liquid's box, or the tank's walls.

uniform mat4 u_mvp;
uniform vec4 u_rects[64];   // [x_min, y_min, x_max, y_max], metres

out vec2 v_world;

void main() {
    vec4 r = u_rects[gl_InstanceID];
    vec2 corner = vec2(float(gl_VertexID & 1), float(gl_VertexID >> 1));
    v_world = mix(r.xy, r.zw, corner);
    gl_Position = u_mvp * vec4(v_world, 0.0, 1.0);
}

#version 140
// Point sprites whose on-screen size follows perspective: a droplet of world diameter a_size
// spans a_size * u_point_scale / w pixels, the same as any other object at that depth.

uniform mat4 u_mvp;
uniform float u_point_scale;

in vec3 a_pos;
in float a_size;
in vec4 a_colour;

out vec4 v_colour;

void main() {
    gl_Position = u_mvp * vec4(a_pos, 1.0);
    gl_PointSize = max(a_size * u_point_scale / gl_Position.w, 1.0);
    v_colour = a_colour;
}

#version 140
// Point sprites whose on-screen size follows perspective: a droplet of world diameter a_size
// spans a_size * u_point_scale / w pixels, the same as any other object at that depth.

uniform mat4 u_mvp;
uniform float u_point_scale;
uniform vec2 u_viewport;

in vec3 a_pos;
in float a_size;
in vec4 a_colour;

out vec4 v_colour;
// The sprite's centre in window pixels and its radius in pixels, for the fragment shader.
flat out vec2 v_centre;
flat out float v_radius;

void main() {
    gl_Position = u_mvp * vec4(a_pos, 1.0);
    gl_PointSize = max(a_size * u_point_scale / gl_Position.w, 1.0);
    v_colour = a_colour;
    v_centre = (gl_Position.xy / gl_Position.w * 0.5 + 0.5) * u_viewport;
    v_radius = 0.5 * gl_PointSize;
}

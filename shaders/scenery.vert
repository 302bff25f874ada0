#version 140
// The surroundings' geometry: the sky's box round the eye, the ground with the deck, and the
// pool's walls. Plain world-space triangles; each kind has its own fragment shader.

uniform mat4 u_mvp;

in vec3 a_pos;
in vec3 a_normal;

out vec3 v_world;
flat out vec3 v_normal;

void main() {
    v_world = a_pos;
    v_normal = a_normal;
    gl_Position = u_mvp * vec4(a_pos, 1.0);
}

// The sky's box: each pixel shows the sky along its ray from the eye.

uniform vec3 u_eye;

in vec3 v_world;

out vec4 frag_colour;

void main() {
    frag_colour = vec4(min(sky(normalize(v_world - u_eye)), vec3(1.0)), 1.0);
}

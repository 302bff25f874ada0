#version 140
// One quad over the pixels the CPU-splatted sprite layer touched (u_rect: x0, y0, x1, y1 in
// normalised device coordinates), its corners from the vertex index: no vertex buffer.

uniform vec4 u_rect;

void main() {
    vec2 corner = vec2(float(gl_VertexID & 1), float(gl_VertexID >> 1));
    gl_Position = vec4(mix(u_rect.xy, u_rect.zw, corner), 0.0, 1.0);
}

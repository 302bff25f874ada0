#version 140
// The water surface. Geometry is a coarse mesh (u_mesh quads per axis, made from gl_VertexID,
// no vertex attributes) displaced by the heights; the lighting detail comes from the full
// height texture in the fragment shader. Small triangles are what a software rasteriser pays
// for, and a wave a few cells long shows in the normals, not in the silhouette.

uniform mat4 u_mvp;
uniform sampler2D u_heights;
uniform ivec2 u_mesh;      // quads along x and z
uniform vec2 u_first;      // world (x, z) of the first cell centre
uniform vec2 u_span;       // world distance from the first to the last cell centre
uniform vec2 u_texel;      // 1 / (cols, rows)
uniform vec3 u_eye;
uniform vec3 u_light_dir;  // unit length

out vec2 v_uv;
// Unit view and half vectors. They vary slowly over a mesh quad (about 1° across one at the
// default scenes' distances), so interpolating them costs no visible accuracy and saves the
// fragment shader two normalisations per pixel.
out vec3 v_view;
out vec3 v_half;

void main() {
    int row = gl_VertexID / (u_mesh.x + 1);
    int col = gl_VertexID - row * (u_mesh.x + 1);
    vec2 f = vec2(float(col) / float(u_mesh.x), float(row) / float(u_mesh.y));
    vec2 xz = u_first + f * u_span;
    // Cell centres sit at texel centres.
    vec2 uv = (0.5 + f * (1.0 / u_texel - 1.0)) * u_texel;
    float y = textureLod(u_heights, uv, 0.0).r;
    vec3 world = vec3(xz.x, y, xz.y);
    // Texture coordinates are linear in x and z, so interpolating them is exact.
    v_uv = uv;
    v_view = normalize(u_eye - world);
    v_half = normalize(u_light_dir + v_view);
    gl_Position = u_mvp * vec4(world, 1.0);
}

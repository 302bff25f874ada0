#version 140
// The water surface. Geometry is a coarse mesh (u_mesh quads per axis, made from gl_VertexID,
// no vertex attributes) displaced by the heights averaged over each vertex's share of the grid
// (one texel per vertex), so the silhouette follows the large waves without the point-sampled
// bumps a coarse mesh would make of ripples; the lighting detail comes from the full slope
// texture in the fragment shader. Small triangles are what a software rasteriser pays for.

uniform mat4 u_mvp;
uniform sampler2D u_heights;   // (u_mesh + 1) texels per axis, one per vertex
uniform ivec2 u_mesh;      // quads along x and z
uniform vec2 u_first;      // world (x, z) of the first cell centre
uniform vec2 u_span;       // world distance from the first to the last cell centre
uniform vec2 u_texel;      // 1 / (cols, rows)
uniform vec3 u_eye;

out vec2 v_uv;
out vec3 v_world;
// From the surface point to the eye, not normalised: linear over a triangle, so interpolated
// exactly however large the triangle (the coarse meshes' are; `water_mesh`), and normalised per
// pixel.
out vec3 v_view;

void main() {
    int row = gl_VertexID / (u_mesh.x + 1);
    int col = gl_VertexID - row * (u_mesh.x + 1);
    vec2 f = vec2(float(col) / float(u_mesh.x), float(row) / float(u_mesh.y));
    vec2 xz = u_first + f * u_span;
    float y = texelFetch(u_heights, ivec2(col, row), 0).r;
    vec3 world = vec3(xz.x, y, xz.y);
    // Cell centres sit at texel centres; texture coordinates are linear in x and z, so
    // interpolating them is exact.
    v_uv = (0.5 + f * (1.0 / u_texel - 1.0)) * u_texel;
    v_world = world;
    v_view = u_eye - world;
    gl_Position = u_mvp * vec4(world, 1.0);
}

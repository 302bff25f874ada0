//! Vertex arrays over one interleaved buffer of floats.

use gl::types::GLuint;

/// A new vertex array and its vertex buffer, with `attributes` (location, floats, byte offset
/// in a vertex) read from vertices `stride` bytes apart. Leaves neither bound.
pub fn float_array(stride: usize, attributes: &[(GLuint, i32, usize)]) -> (GLuint, GLuint) {
    let (mut vao, mut vbo) = (0, 0);
    unsafe {
        gl::GenVertexArrays(1, &mut vao);
        gl::GenBuffers(1, &mut vbo);
        gl::BindVertexArray(vao);
        gl::BindBuffer(gl::ARRAY_BUFFER, vbo);
        for &(location, floats, offset) in attributes {
            gl::EnableVertexAttribArray(location);
            gl::VertexAttribPointer(
                location,
                floats,
                gl::FLOAT,
                gl::FALSE,
                stride as i32,
                offset as *const _,
            );
        }
        gl::BindVertexArray(0);
        gl::BindBuffer(gl::ARRAY_BUFFER, 0);
    }
    (vao, vbo)
}

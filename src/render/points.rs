//! The point-sprite pipeline: one VAO, one streamed vertex buffer, one program.

use std::mem::{offset_of, size_of};

use gl::types::{GLint, GLuint};

use super::RenderError;
use super::shader::Program;
use crate::camera::Camera;
use crate::draw::PointSprite;
use crate::shader_source;

pub struct Points {
    program: Program,
    vao: GLuint,
    vbo: GLuint,
    u_mvp: GLint,
    u_point_scale: GLint,
    u_viewport: GLint,
}

impl Points {
    pub fn new() -> Result<Points, RenderError> {
        let program = Program::new(shader_source!("points.vert"), shader_source!("points.frag"))?;
        let u_mvp = program.uniform("u_mvp")?;
        let u_point_scale = program.uniform("u_point_scale")?;
        let u_viewport = program.uniform("u_viewport")?;
        let attrs = [
            ("a_pos", 3, offset_of!(PointSprite, pos)),
            ("a_size", 1, offset_of!(PointSprite, size)),
            ("a_colour", 4, offset_of!(PointSprite, colour)),
        ];
        let (mut vao, mut vbo) = (0, 0);
        unsafe {
            gl::GenVertexArrays(1, &mut vao);
            gl::GenBuffers(1, &mut vbo);
            gl::BindVertexArray(vao);
            gl::BindBuffer(gl::ARRAY_BUFFER, vbo);
            for (name, n, offset) in attrs {
                let loc = program.attribute(name)?;
                gl::EnableVertexAttribArray(loc);
                gl::VertexAttribPointer(
                    loc,
                    n,
                    gl::FLOAT,
                    gl::FALSE,
                    size_of::<PointSprite>() as i32,
                    offset as *const _,
                );
            }
            gl::BindVertexArray(0);
        }
        Ok(Points {
            program,
            vao,
            vbo,
            u_mvp,
            u_point_scale,
            u_viewport,
        })
    }

    /// Draw `points` in order, alpha-blended, not writing depth (translucent sprites must not
    /// hide each other by draw order); `depth_test` tests them against what is already drawn
    /// (a surface), and is off when nothing is, so the depth buffer is never touched.
    pub fn draw(
        &self,
        points: &[PointSprite],
        camera: &Camera,
        viewport: (u32, u32),
        depth_test: bool,
    ) -> u64 {
        if points.is_empty() {
            return 0;
        }
        unsafe {
            gl::UseProgram(self.program.id);
            gl::UniformMatrix4fv(self.u_mvp, 1, gl::FALSE, camera.mvp().as_ref().as_ptr());
            gl::Uniform1f(self.u_point_scale, camera.point_scale(viewport.1));
            gl::Uniform2f(self.u_viewport, viewport.0 as f32, viewport.1 as f32);
            gl::BindVertexArray(self.vao);
            gl::BindBuffer(gl::ARRAY_BUFFER, self.vbo);
            // Re-specifying the whole store each frame lets the driver orphan the old one
            // instead of waiting for the previous draw to finish with it.
            gl::BufferData(
                gl::ARRAY_BUFFER,
                size_of_val(points) as isize,
                points.as_ptr() as *const _,
                gl::STREAM_DRAW,
            );
            gl::Enable(gl::BLEND);
            gl::BlendFuncSeparate(
                gl::SRC_ALPHA,
                gl::ONE_MINUS_SRC_ALPHA,
                gl::ONE,
                gl::ONE_MINUS_SRC_ALPHA,
            );
            if depth_test {
                gl::Enable(gl::DEPTH_TEST);
            } else {
                gl::Disable(gl::DEPTH_TEST);
            }
            gl::DepthMask(gl::FALSE);
            gl::DrawArrays(gl::POINTS, 0, points.len() as i32);
            gl::DepthMask(gl::TRUE);
            gl::Disable(gl::BLEND);
            gl::BindVertexArray(0);
        }
        1
    }
}

impl Drop for Points {
    fn drop(&mut self) {
        unsafe {
            gl::DeleteBuffers(1, &self.vbo);
            gl::DeleteVertexArrays(1, &self.vao);
        }
    }
}

//! The height-field pipeline. Each frame the heights go into an R32F texture and their
//! central-difference slopes into an RG16F texture, one texel per cell; a coarse mesh (its index
//! buffer built once per grid) is displaced by the heights in the vertex shader, and the fragment
//! shader lights every pixel with the normal from the bilinearly sampled slopes.
//!
//! Shaped by what llvmpipe pays (1280×720, 256² grid, measured): about 0.37 µs per triangle —
//! the full grid as 130k triangles took 48 ms a frame, a 64² mesh 3 ms, a 32² mesh under 1 ms —
//! and about 0.9 ms per float texture fetch per pixel, so the slopes are computed once per cell
//! here (0.1 ms) rather than from four height fetches per pixel; half floats (11-bit mantissa,
//! ample for a normal) sample faster than f32 there (surface-rain 98 → 103 frames/s, best of 3). A wave a few cells long shows
//! in the normals, not in the silhouette, so the coarse mesh loses nothing visible.

use gl::types::{GLint, GLuint};
use rayon::prelude::*;

use super::RenderError;
use super::shader::Program;
use crate::camera::Camera;
use crate::draw::SurfaceDraw;
use crate::shader_source;

/// Most quads of the render mesh along each axis.
pub const MESH_QUADS_MAX: u32 = 32;

pub struct Surface {
    program: Program,
    vao: GLuint,
    ebo: GLuint,
    /// Heights (R32F) for the vertex shader, slopes (RG16F) for the fragment shader.
    textures: [GLuint; 2],
    mesh: (u32, u32),
    /// (∂u/∂x, ∂u/∂z) per cell.
    slopes: Vec<[f32; 2]>,
    /// Grid the index buffer was built for, and its index count.
    grid: (u32, u32),
    indices: i32,
    uniforms: Uniforms,
}

struct Uniforms {
    mvp: GLint,
    heights: GLint,
    slopes: GLint,
    mesh: GLint,
    first: GLint,
    span: GLint,
    texel: GLint,
    eye: GLint,
    light_dir: GLint,
    colour: GLint,
    sky: GLint,
    shininess: GLint,
}

impl Surface {
    pub fn new() -> Result<Surface, RenderError> {
        let program = Program::new(
            shader_source!("surface.vert"),
            shader_source!("surface.frag"),
        )?;
        let u = |n: &str| program.uniform(n);
        let uniforms = Uniforms {
            mvp: u("u_mvp")?,
            heights: u("u_heights")?,
            slopes: u("u_slopes")?,
            mesh: u("u_mesh")?,
            first: u("u_first")?,
            span: u("u_span")?,
            texel: u("u_texel")?,
            eye: u("u_eye")?,
            light_dir: u("u_light_dir")?,
            colour: u("u_colour")?,
            sky: u("u_sky")?,
            shininess: u("u_shininess")?,
        };
        let (mut vao, mut ebo, mut textures) = (0, 0, [0; 2]);
        unsafe {
            gl::GenVertexArrays(1, &mut vao);
            gl::GenBuffers(1, &mut ebo);
            gl::GenTextures(2, textures.as_mut_ptr());
        }
        Ok(Surface {
            program,
            vao,
            ebo,
            textures,
            mesh: (0, 0),
            slopes: Vec::new(),
            grid: (0, 0),
            indices: 0,
            uniforms,
        })
    }

    /// Two triangles per quad of the render mesh, and a height texture of the grid's size.
    fn build(&mut self, cols: u32, rows: u32) {
        let (mx, mz) = (
            (cols - 1).min(MESH_QUADS_MAX),
            (rows - 1).min(MESH_QUADS_MAX),
        );
        let mut idx = Vec::with_capacity(6 * mx as usize * mz as usize);
        for r in 0..mz {
            for c in 0..mx {
                let a = r * (mx + 1) + c;
                let (b, d, e) = (a + 1, a + mx + 1, a + mx + 2);
                idx.extend_from_slice(&[a, d, b, b, d, e]);
            }
        }
        unsafe {
            gl::BindVertexArray(self.vao);
            gl::BindBuffer(gl::ELEMENT_ARRAY_BUFFER, self.ebo);
            gl::BufferData(
                gl::ELEMENT_ARRAY_BUFFER,
                size_of_val(idx.as_slice()) as isize,
                idx.as_ptr() as *const _,
                gl::STATIC_DRAW,
            );
            gl::BindVertexArray(0);
            for (texture, format, layout) in [
                (self.textures[0], gl::R32F, gl::RED),
                (self.textures[1], gl::RG16F, gl::RG),
            ] {
                gl::BindTexture(gl::TEXTURE_2D, texture);
                gl::TexImage2D(
                    gl::TEXTURE_2D,
                    0,
                    format as i32,
                    cols as i32,
                    rows as i32,
                    0,
                    layout,
                    gl::FLOAT,
                    std::ptr::null(),
                );
                // Bilinear between cell centres; clamped at the edges like the simulation.
                for (k, v) in [
                    (gl::TEXTURE_MIN_FILTER, gl::LINEAR),
                    (gl::TEXTURE_MAG_FILTER, gl::LINEAR),
                    (gl::TEXTURE_WRAP_S, gl::CLAMP_TO_EDGE),
                    (gl::TEXTURE_WRAP_T, gl::CLAMP_TO_EDGE),
                ] {
                    gl::TexParameteri(gl::TEXTURE_2D, k, v as i32);
                }
                gl::TexParameteri(gl::TEXTURE_2D, gl::TEXTURE_MAX_LEVEL, 0);
            }
        }
        self.grid = (cols, rows);
        self.mesh = (mx, mz);
        self.indices = idx.len() as i32;
    }

    /// Draw the surface opaque, writing depth, so particles drawn after it are hidden behind
    /// waves.
    pub fn draw(
        &mut self,
        s: &SurfaceDraw,
        camera: &Camera,
        eye: [f32; 3],
    ) -> Result<u64, RenderError> {
        if s.cols < 2 || s.rows < 2 || s.heights.len() != (s.cols * s.rows) as usize {
            return Err(RenderError::Config(format!(
                "surface draw data holds {} heights for a {}×{} grid",
                s.heights.len(),
                s.cols,
                s.rows
            )));
        }
        if self.grid != (s.cols, s.rows) {
            self.build(s.cols, s.rows);
        }
        fill_slopes(&mut self.slopes, s);
        let u = &self.uniforms;
        let h = s.cell_size;
        unsafe {
            gl::PixelStorei(gl::UNPACK_ALIGNMENT, 4);
            let uploads = [
                (self.textures[0], gl::RED, s.heights.as_ptr() as *const _),
                (self.textures[1], gl::RG, self.slopes.as_ptr() as *const _),
            ];
            for (unit, (texture, layout, data)) in uploads.into_iter().enumerate() {
                gl::ActiveTexture(gl::TEXTURE0 + unit as u32);
                gl::BindTexture(gl::TEXTURE_2D, texture);
                gl::TexSubImage2D(
                    gl::TEXTURE_2D,
                    0,
                    0,
                    0,
                    s.cols as i32,
                    s.rows as i32,
                    layout,
                    gl::FLOAT,
                    data,
                );
            }
            gl::UseProgram(self.program.id);
            gl::Uniform1i(u.heights, 0);
            gl::Uniform1i(u.slopes, 1);
            gl::UniformMatrix4fv(u.mvp, 1, gl::FALSE, camera.mvp().as_ref().as_ptr());
            gl::Uniform2i(u.mesh, self.mesh.0 as i32, self.mesh.1 as i32);
            gl::Uniform2f(u.first, s.origin[0] + 0.5 * h, s.origin[1] + 0.5 * h);
            gl::Uniform2f(u.span, (s.cols - 1) as f32 * h, (s.rows - 1) as f32 * h);
            gl::Uniform2f(u.texel, 1.0 / s.cols as f32, 1.0 / s.rows as f32);
            gl::Uniform3fv(u.eye, 1, eye.as_ptr());
            let light = glam::Vec3::from(s.light_dir).normalize_or(glam::Vec3::Y);
            gl::Uniform3fv(u.light_dir, 1, light.as_ref().as_ptr());
            gl::Uniform3fv(u.colour, 1, s.colour.as_ptr());
            gl::Uniform3fv(u.sky, 1, s.sky_colour.as_ptr());
            gl::Uniform1f(u.shininess, s.shininess);
            gl::Enable(gl::DEPTH_TEST);
            gl::DepthMask(gl::TRUE);
            gl::BindVertexArray(self.vao);
            gl::DrawElements(
                gl::TRIANGLES,
                self.indices,
                gl::UNSIGNED_INT,
                std::ptr::null(),
            );
            gl::BindVertexArray(0);
        }
        Ok(1)
    }
}

/// Central-difference slopes per cell, with clamped edges as in the simulation (`u[−1] = u[0]`,
/// so the edge difference spans one cell, not two).
fn fill_slopes(slopes: &mut Vec<[f32; 2]>, s: &SurfaceDraw) {
    let (cols, rows) = (s.cols as usize, s.rows as usize);
    slopes.resize(cols * rows, [0.0; 2]);
    let inv = 1.0 / (2.0 * s.cell_size);
    let u = &s.heights;
    slopes
        .par_chunks_mut(cols)
        .enumerate()
        .for_each(|(i, out)| {
            let up = &u[i.saturating_sub(1) * cols..][..cols];
            let row = &u[i * cols..][..cols];
            let down = &u[(i + 1).min(rows - 1) * cols..][..cols];
            for (j, t) in out.iter_mut().enumerate() {
                let l = row[j.saturating_sub(1)];
                let r = row[(j + 1).min(cols - 1)];
                *t = [(r - l) * inv, (down[j] - up[j]) * inv];
            }
        });
}

impl Drop for Surface {
    fn drop(&mut self) {
        unsafe {
            gl::DeleteTextures(2, self.textures.as_ptr());
            gl::DeleteBuffers(1, &self.ebo);
            gl::DeleteVertexArrays(1, &self.vao);
        }
    }
}

//! The liquid pipeline: an SPH fluid drawn as one body of water in its tank. Each frame the CPU
//! builds the particles' density field (`liquid_field`) and uploads it as one RGBA16F texture;
//! one rectangle over the box is shaded from it (`liquid.frag`) and the walls are solid
//! rectangles (`liquid_wall.frag`). Foam is not drawn here: it is point sprites, drawn after.
//!
//! Chosen by measuring (1280×720, llvmpipe on 2 cores, `--stats` draw row, dam break at
//! sph.spacing = 0.005, 6,400 particles): the figures are in docs/throughput.md.

use gl::types::{GLint, GLuint};

use super::RenderError;
use super::liquid_field::{Field, THRESHOLD};
use super::shader::Program;
use super::texture::{self, Filter};
use crate::camera::Camera;
use crate::draw::LiquidDraw;
use crate::shader_source;

/// Rectangles one draw call takes (`u_rects` in liquid.vert).
const RECTS: usize = 64;

/// The field's texture never exceeds this per side (GL 3.1 promises 1024; every driver splash
/// meets has 8192 or more): a larger box gets coarser cells.
const MAX_SIDE: usize = 4096;

pub struct Liquid {
    body: Program,
    walls: Program,
    vao: GLuint,
    texture: GLuint,
    /// The texture's size, (0, 0) before the first frame.
    size: (usize, usize),
    max_side: usize,
    field: Field,
    body_u: BodyUniforms,
    wall_u: WallUniforms,
}

struct BodyUniforms {
    mvp: GLint,
    rects: GLint,
    field: GLint,
    domain: GLint,
    threshold: GLint,
    colour: GLint,
    deep: GLint,
    rim: GLint,
    depth: GLint,
    edge: GLint,
}

struct WallUniforms {
    mvp: GLint,
    rects: GLint,
    domain: GLint,
    wall: GLint,
    thickness: GLint,
}

impl Liquid {
    pub fn new() -> Result<Liquid, RenderError> {
        let body = Program::new(shader_source!("liquid.vert"), shader_source!("liquid.frag"))?;
        let walls = Program::new(
            shader_source!("liquid.vert"),
            shader_source!("liquid_wall.frag"),
        )?;
        let u = |n: &str| body.uniform(n);
        let body_u = BodyUniforms {
            mvp: u("u_mvp")?,
            rects: u("u_rects")?,
            field: u("u_field")?,
            domain: u("u_domain")?,
            threshold: u("u_threshold")?,
            colour: u("u_colour")?,
            deep: u("u_deep")?,
            rim: u("u_rim")?,
            depth: u("u_depth")?,
            edge: u("u_edge")?,
        };
        let w = |n: &str| walls.uniform(n);
        let wall_u = WallUniforms {
            mvp: w("u_mvp")?,
            rects: w("u_rects")?,
            domain: w("u_domain")?,
            wall: w("u_wall")?,
            thickness: w("u_thickness")?,
        };
        let (mut vao, mut texture, mut max) = (0, 0, 0);
        unsafe {
            gl::GenVertexArrays(1, &mut vao);
            gl::GenTextures(1, &mut texture);
            gl::GetIntegerv(gl::MAX_TEXTURE_SIZE, &mut max);
        }
        Ok(Liquid {
            body,
            walls,
            vao,
            texture,
            size: (0, 0),
            max_side: (max.max(1) as usize).min(MAX_SIDE),
            field: Field::default(),
            body_u,
            wall_u,
        })
    }

    /// A texture of the field's size, bilinear between cell centres and clamped at the box.
    fn allocate(&mut self, cols: usize, rows: usize) {
        texture::allocate(
            self.texture,
            gl::RGBA32F,
            gl::RGBA,
            gl::FLOAT,
            (cols as u32, rows as u32),
            Filter::Linear,
        );
        self.size = (cols, rows);
    }

    /// Draw the walls opaque and the liquid blended over what is behind it (its edge is
    /// anti-aliased by coverage); neither tests nor writes depth (the scene is one plane).
    pub fn draw(&mut self, l: &LiquidDraw, camera: &Camera) -> Result<u64, RenderError> {
        let d = l.domain;
        if !(d[2] > d[0] && d[3] > d[1] && l.spacing > 0.0 && l.depth > 0.0) {
            return Err(RenderError::Config(format!(
                "liquid draw data with box {d:?}, spacing {} and depth {}",
                l.spacing, l.depth
            )));
        }
        let mvp = camera.mvp();
        let mut calls = 0;
        unsafe {
            gl::Disable(gl::DEPTH_TEST);
            gl::DepthMask(gl::FALSE);
            gl::BindVertexArray(self.vao);
        }
        if !l.walls.is_empty() {
            let u = &self.wall_u;
            // The walls' thickness: the thinner side of the thickest wall.
            let thickness = l
                .walls
                .iter()
                .map(|r| (r[2] - r[0]).min(r[3] - r[1]))
                .fold(0.0f32, f32::max)
                .max(1e-6);
            unsafe {
                gl::UseProgram(self.walls.id);
                gl::UniformMatrix4fv(u.mvp, 1, gl::FALSE, mvp.as_ref().as_ptr());
                gl::Uniform4fv(u.domain, 1, d.as_ptr());
                gl::Uniform3fv(u.wall, 1, l.wall_colour.as_ptr());
                gl::Uniform1f(u.thickness, thickness);
            }
            for batch in l.walls.chunks(RECTS) {
                unsafe {
                    gl::Uniform4fv(u.rects, batch.len() as i32, batch.as_ptr() as *const f32);
                    gl::DrawArraysInstanced(gl::TRIANGLE_STRIP, 0, 4, batch.len() as i32);
                }
                calls += 1;
            }
        }
        self.field.build(l, self.max_side);
        let (cols, rows) = (self.field.cols, self.field.rows);
        if self.size != (cols, rows) {
            self.allocate(cols, rows);
        }
        let u = &self.body_u;
        unsafe {
            gl::ActiveTexture(gl::TEXTURE0);
            gl::BindTexture(gl::TEXTURE_2D, self.texture);
            // Rows of 16-byte texels are always 4-aligned.
            gl::PixelStorei(gl::UNPACK_ALIGNMENT, 4);
            gl::TexSubImage2D(
                gl::TEXTURE_2D,
                0,
                0,
                0,
                cols as i32,
                rows as i32,
                gl::RGBA,
                gl::FLOAT,
                self.field.texels.as_ptr() as *const _,
            );
            gl::UseProgram(self.body.id);
            gl::UniformMatrix4fv(u.mvp, 1, gl::FALSE, mvp.as_ref().as_ptr());
            gl::Uniform1i(u.field, 0);
            gl::Uniform4fv(u.domain, 1, d.as_ptr());
            gl::Uniform1f(u.threshold, THRESHOLD);
            gl::Uniform3fv(u.colour, 1, l.colour.as_ptr());
            gl::Uniform3fv(u.deep, 1, l.deep_colour.as_ptr());
            gl::Uniform3fv(u.rim, 1, l.rim_colour.as_ptr());
            gl::Uniform1f(u.depth, l.depth);
            // The rim spans the particles' outer row: about one spacing.
            gl::Uniform1f(u.edge, 0.75 * l.spacing);
            gl::Enable(gl::BLEND);
            gl::BlendFuncSeparate(
                gl::SRC_ALPHA,
                gl::ONE_MINUS_SRC_ALPHA,
                gl::ONE,
                gl::ONE_MINUS_SRC_ALPHA,
            );
        }
        for batch in self.field.tiles.chunks(RECTS) {
            unsafe {
                gl::Uniform4fv(u.rects, batch.len() as i32, batch.as_ptr() as *const f32);
                gl::DrawArraysInstanced(gl::TRIANGLE_STRIP, 0, 4, batch.len() as i32);
            }
            calls += 1;
        }
        unsafe {
            gl::Disable(gl::BLEND);
            gl::DepthMask(gl::TRUE);
            gl::BindVertexArray(0);
        }
        Ok(calls)
    }
}

impl Drop for Liquid {
    fn drop(&mut self) {
        unsafe {
            gl::DeleteTextures(1, &self.texture);
            gl::DeleteVertexArrays(1, &self.vao);
        }
    }
}

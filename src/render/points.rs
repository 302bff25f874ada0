//! The point-sprite pipeline. Two ways to one picture:
//! - GL points: one VAO, one streamed vertex buffer, one program (shaders/points.*);
//! - on a software driver, sprites splatted on the CPU (`splat`) into a layer that one quad
//!   blends over the frame (shaders/sprite_layer.*): llvmpipe's cost per point, not its fill,
//!   made 100,000 sprites take ~100 ms a frame (`cargo bench --bench sprites`).
//!
//! Sprites tested against a surface's depth, or drawn into a multisampled target, always go
//! through GL: the layer has neither depth nor samples.

use std::ffi::CStr;
use std::mem::{offset_of, size_of};

use gl::types::{GLint, GLuint};

use super::RenderError;
use super::shader::Program;
use super::splat::{Layer, Rect};
use super::texture::{self, Filter};
use super::vertex;
use crate::camera::Camera;
use crate::draw::PointSprite;
use crate::shader_source;

/// How sprites reach the frame. Both draw the same discs (to within the golden tolerance,
/// `tests/integration/sprites.rs`); which is faster depends on the driver and the frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpritePath {
    /// GL points, shaded by points.frag: for GPUs, and for sprites depth-tested on a surface.
    Gl,
    /// Splatted on the CPU, blended over the frame as one layer.
    Cpu,
    /// Per frame, whichever costs less on a software driver (`PIXELS_PER_SPRITE`).
    Auto,
}

impl SpritePath {
    /// The path for the current context's driver: `Auto` on Mesa's software rasterisers, GL
    /// points on anything else.
    pub fn for_current_driver() -> SpritePath {
        let renderer = unsafe {
            let p = gl::GetString(gl::RENDERER);
            if p.is_null() {
                return SpritePath::Gl;
            }
            CStr::from_ptr(p as *const _)
                .to_string_lossy()
                .to_lowercase()
        };
        if renderer.contains("llvmpipe") || renderer.contains("softpipe") {
            SpritePath::Auto
        } else {
            SpritePath::Gl
        }
    }
}

/// Below this many box pixels per sprite the CPU path pays (see `Points::draw`).
const PIXELS_PER_SPRITE: usize = 50;

pub struct Points {
    pub path: SpritePath,
    program: Program,
    vao: GLuint,
    vbo: GLuint,
    u_mvp: GLint,
    u_point_scale: GLint,
    u_viewport: GLint,
    /// Built on the first frame the CPU path draws.
    layer: Option<LayerPipeline>,
}

/// The CPU path's layer, its texture and the quad that blends it over the frame.
struct LayerPipeline {
    layer: Layer,
    program: Program,
    texture: GLuint,
    vao: GLuint,
    u_rect: GLint,
}

impl LayerPipeline {
    fn new(width: u32, height: u32) -> Result<LayerPipeline, RenderError> {
        let program = Program::new(
            shader_source!("sprite_layer.vert"),
            shader_source!("sprite_layer.frag"),
        )?;
        let u_rect = program.uniform("u_rect")?;
        let u_layer = program.uniform("u_layer")?;
        let (mut texture, mut vao) = (0, 0);
        unsafe {
            gl::UseProgram(program.id);
            gl::Uniform1i(u_layer, 0);
            gl::GenTextures(1, &mut texture);
            texture::allocate(
                texture,
                gl::RGBA8,
                gl::RGBA,
                gl::UNSIGNED_BYTE,
                (width, height),
                Filter::Nearest,
            );
            gl::BindTexture(gl::TEXTURE_2D, 0);
            // Core profiles draw only with a VAO bound, even one without attributes.
            gl::GenVertexArrays(1, &mut vao);
        }
        Ok(LayerPipeline {
            layer: Layer::new(width, height),
            program,
            texture,
            vao,
            u_rect,
        })
    }

    /// Blend the layer `Layer::project` filled over the frame.
    fn draw(&mut self) {
        let l = &mut self.layer;
        l.render();
        let Some(r) = l.dirty else {
            return;
        };
        let (w, h) = (l.width as f32, l.height as f32);
        unsafe {
            gl::ActiveTexture(gl::TEXTURE0);
            gl::BindTexture(gl::TEXTURE_2D, self.texture);
            // Only the touched rectangle travels.
            gl::PixelStorei(gl::UNPACK_ALIGNMENT, 4);
            gl::PixelStorei(gl::UNPACK_ROW_LENGTH, l.width as i32);
            gl::PixelStorei(gl::UNPACK_SKIP_PIXELS, r.x0 as i32);
            gl::PixelStorei(gl::UNPACK_SKIP_ROWS, r.y0 as i32);
            gl::TexSubImage2D(
                gl::TEXTURE_2D,
                0,
                r.x0 as i32,
                r.y0 as i32,
                r.width() as i32,
                r.height() as i32,
                gl::RGBA,
                gl::UNSIGNED_BYTE,
                l.rgba.as_ptr() as *const _,
            );
            gl::PixelStorei(gl::UNPACK_ROW_LENGTH, 0);
            gl::PixelStorei(gl::UNPACK_SKIP_PIXELS, 0);
            gl::PixelStorei(gl::UNPACK_SKIP_ROWS, 0);
            gl::UseProgram(self.program.id);
            let ndc = |v: usize, n: f32| v as f32 / n * 2.0 - 1.0;
            gl::Uniform4f(
                self.u_rect,
                ndc(r.x0, w),
                ndc(r.y0, h),
                ndc(r.x1, w),
                ndc(r.y1, h),
            );
            gl::BindVertexArray(self.vao);
            gl::Enable(gl::BLEND);
            gl::BlendFunc(gl::ONE, gl::ONE_MINUS_SRC_ALPHA);
            gl::Disable(gl::DEPTH_TEST);
            gl::DepthMask(gl::FALSE);
            gl::DrawArrays(gl::TRIANGLE_STRIP, 0, 4);
            gl::DepthMask(gl::TRUE);
            gl::Disable(gl::BLEND);
            gl::BindVertexArray(0);
            gl::BindTexture(gl::TEXTURE_2D, 0);
        }
    }
}

impl Drop for LayerPipeline {
    fn drop(&mut self) {
        unsafe {
            gl::DeleteTextures(1, &self.texture);
            gl::DeleteVertexArrays(1, &self.vao);
        }
    }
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
        let mut located = Vec::new();
        for (name, floats, offset) in attrs {
            located.push((program.attribute(name)?, floats, offset));
        }
        let (vao, vbo) = vertex::float_array(size_of::<PointSprite>(), &located);
        Ok(Points {
            path: SpritePath::for_current_driver(),
            layer: None,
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
        &mut self,
        points: &[PointSprite],
        camera: &Camera,
        viewport: (u32, u32),
        depth_test: bool,
    ) -> Result<u64, RenderError> {
        if points.is_empty() {
            return Ok(0);
        }
        // Multisampling asked for is done by GL: the layer has one sample a pixel.
        let mut samples = 0;
        unsafe { gl::GetIntegerv(gl::SAMPLES, &mut samples) };
        if self.path != SpritePath::Gl && !depth_test && samples <= 1 {
            let fits = self
                .layer
                .as_ref()
                .is_some_and(|p| (p.layer.width as u32, p.layer.height as u32) == viewport);
            if !fits {
                self.layer = None;
                self.layer = Some(LayerPipeline::new(viewport.0, viewport.1)?);
            }
            let p = self.layer.as_mut().expect("just built");
            let touched = p
                .layer
                .project(points, &camera.mvp(), camera.point_scale(viewport.1));
            // The layer costs its touched box (blend, upload, composite: ~30 ns a pixel), a GL
            // point ~1.7 µs more than a splatted sprite (llvmpipe here; benches/sprites.rs):
            // a few sprites over a wide box are cheaper as points.
            let pays = |r: Rect| points.len() * PIXELS_PER_SPRITE >= r.width() * r.height();
            if self.path == SpritePath::Cpu || touched.is_some_and(pays) {
                p.draw();
                return Ok(1);
            }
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
        Ok(1)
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

//! The height-field pipeline. Each frame the grid's central-difference slopes go into an RG32F
//! texture, one texel per cell, and the heights averaged over each vertex's share of the grid
//! into a small R32F texture, one texel per vertex of a coarse mesh (its index buffer built
//! once per grid) that the vertex shader displaces; the fragment shader lights every pixel with
//! the normal from the bilinearly sampled slopes. Where the water is calm at the scale of the
//! mesh, a coarser mesh nested in it is drawn instead, down to one quad (`water_mesh`).
//!
//! Shaped by what llvmpipe pays (1280×720, 256² grid, measured): about 0.37 µs per triangle —
//! the full grid as 130k triangles took 48 ms a frame — and, more than that, the 4×4-pixel
//! blocks a triangle's edges cut: llvmpipe shades a block whole however few of its pixels are
//! covered, so a mesh of small triangles shades the surface's edge blocks over again (a 32²
//! mesh cost 35 % more CPU than a 16² one with a shader that discards every pixel; see
//! `MESH_QUADS_MAX`). The slopes are computed once per cell here (0.1 ms) rather than from
//! four height fetches per pixel. They are uploaded as the f32 they are: half floats were
//! chosen once as faster to sample, but with the encoders below the renderer (`output::png`)
//! RG32F came out ahead end to end, surface-rain at 1280×720 73.8 against 71.2 frames/s (the
//! means of 11 alternated runs in one session, 8 of them won), perhaps because the upload then
//! needs no conversion on the render thread; frames within one level of the half floats'.
//! A wave a few cells long shows in the normals, not in the silhouette, so the coarse mesh
//! loses nothing visible.

use super::RenderError;
use super::shader::Program;
use super::texture::{self, Filter};
use super::water_mesh::{self, HeightSums, Level, Placement};
use crate::camera::Camera;
use crate::draw::{PoolDraw, SkyDraw, SurfaceDraw};
use crate::shader_source;
use gl::types::{GLint, GLuint};

/// Most quads of the render mesh along each axis: 16 cells a quad on the default 256² grid,
/// fine enough for the silhouette of a standing wave of the pool's third mode (53 cells long).
pub const MESH_QUADS_MAX: u32 = 16;

pub struct Surface {
    /// The program and its uniforms, compiled for the values baked into it (its prelude,
    /// [`prelude`]): on the first draw, and again when they change.
    program: Option<(String, Program, Uniforms)>,
    vao: GLuint,
    ebo: GLuint,
    /// Mean heights per mesh vertex (R32F) for the vertex shader, slopes per cell (RG32F) for
    /// the fragment shader.
    textures: [GLuint; 2],
    mesh: (u32, u32),
    /// (∂u/∂x, ∂u/∂z) per cell.
    slopes: Vec<[f32; 2]>,
    /// The grid's height sums, and the mean height per vertex of the full mesh and of the
    /// coarse one drawn instead (`water_mesh`).
    sums: HeightSums,
    vertex_heights: Vec<f32>,
    coarse_heights: Vec<f32>,
    /// Grid the index buffer was built for, and the nested meshes in it (`water_mesh`).
    grid: (u32, u32),
    levels: Vec<Level>,
}

/// What changes from frame to frame (the camera, the heights), or belongs to the vertex shader.
struct Uniforms {
    mvp: GLint,
    heights: GLint,
    slopes: GLint,
    mesh: GLint,
    first: GLint,
    span: GLint,
    texel: GLint,
    eye: GLint,
}

impl Uniforms {
    fn of(program: &Program) -> Result<Uniforms, RenderError> {
        let u = |n: &str| program.uniform(n);
        Ok(Uniforms {
            mvp: u("u_mvp")?,
            heights: u("u_heights")?,
            slopes: u("u_slopes")?,
            mesh: u("u_mesh")?,
            first: u("u_first")?,
            span: u("u_span")?,
            texel: u("u_texel")?,
            eye: u("u_eye")?,
        })
    }
}

/// The `#define`s that bake a render's fixed values into the water's fragment shader: the
/// water's colour and shininess, the sky it reflects, and the pool it shows (or none). Floats
/// are written as Rust's shortest round-trip form, which GLSL reads back to the same `f32`.
fn prelude(s: &SurfaceDraw, sky: &SkyDraw, pool: Option<&PoolDraw>) -> String {
    let f = |x: f32| format!("{x:?}");
    let v3 = |v: [f32; 3]| format!("vec3({:?}, {:?}, {:?})", v[0], v[1], v[2]);
    let (has_pool, lo, hi, clarity, tile_colour, grout, tile) = match pool {
        Some(p) => (
            1.0,
            [
                p.centre[0] - p.half[0],
                p.level - p.depth,
                p.centre[1] - p.half[1],
            ],
            [
                p.centre[0] + p.half[0],
                p.level + p.rim,
                p.centre[1] + p.half[1],
            ],
            p.clarity,
            p.colour,
            p.grout,
            p.tile,
        ),
        // Not read without a pool (the branch folds away), but the code must compile.
        None => (0.0, [0.0; 3], [0.0; 3], 1.0, [0.0; 3], [0.0; 3], 1.0),
    };
    [
        ("u_colour", v3(s.colour)),
        ("u_shininess", f(s.shininess)),
        ("u_has_pool", f(has_pool)),
        ("u_box_lo", v3(lo)),
        ("u_box_hi", v3(hi)),
        ("u_clarity", f(clarity)),
        ("u_tile_colour", v3(tile_colour)),
        ("u_grout", v3(grout)),
        ("u_tile", f(tile)),
        ("u_zenith", v3(sky.zenith)),
        ("u_horizon", v3(sky.horizon)),
        ("u_ground", v3(sky.ground)),
        ("u_sun", v3(sky.sun)),
    ]
    .iter()
    .fold("#define BAKED\n".to_string(), |mut out, (name, value)| {
        out.push_str(&format!("#define {name} {value}\n"));
        out
    })
}

impl Surface {
    pub fn new() -> Result<Surface, RenderError> {
        let (mut vao, mut ebo, mut textures) = (0, 0, [0; 2]);
        unsafe {
            gl::GenVertexArrays(1, &mut vao);
            gl::GenBuffers(1, &mut ebo);
            gl::GenTextures(2, textures.as_mut_ptr());
        }
        Ok(Surface {
            program: None,
            vao,
            ebo,
            textures,
            mesh: (0, 0),
            slopes: Vec::new(),
            sums: HeightSums::default(),
            vertex_heights: Vec::new(),
            coarse_heights: Vec::new(),
            grid: (0, 0),
            levels: Vec::new(),
        })
    }

    /// The render mesh and the coarser ones nested in it (`water_mesh`), and the textures of
    /// the grid's size.
    fn build(&mut self, cols: u32, rows: u32) {
        let (mx, mz) = (
            (cols - 1).min(MESH_QUADS_MAX),
            (rows - 1).min(MESH_QUADS_MAX),
        );
        let (levels, idx) = water_mesh::build((mx, mz));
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
            for (texture, format, layout, size) in [
                (self.textures[0], gl::R32F, gl::RED, (mx + 1, mz + 1)),
                (self.textures[1], gl::RG32F, gl::RG, (cols, rows)),
            ] {
                // Bilinear between cell centres; clamped at the edges like the simulation.
                texture::allocate(texture, format, layout, gl::FLOAT, size, Filter::Linear);
            }
        }
        self.grid = (cols, rows);
        self.mesh = (mx, mz);
        self.levels = levels;
    }

    /// The water's program for the fixed values `baked` ([`prelude`]): compiled on the first
    /// draw, and again only when they change.
    fn specialise(&mut self, baked: String) -> Result<(), RenderError> {
        if self.program.as_ref().is_none_or(|(p, ..)| *p != baked) {
            let program = Program::specialised(
                shader_source!("surface.vert"),
                shader_source!("surface.frag", "scenery.glsl"),
                &baked,
            )?;
            let uniforms = Uniforms::of(&program)?;
            self.program = Some((baked, program, uniforms));
        }
        Ok(())
    }

    /// Draw the surface opaque, writing depth, so particles drawn after it are hidden behind
    /// waves. It reflects `sky` and shows `pool` through itself, on a frame of `viewport`
    /// pixels.
    pub fn draw(
        &mut self,
        s: &SurfaceDraw,
        sky: &SkyDraw,
        pool: Option<&PoolDraw>,
        camera: &Camera,
        viewport: (u32, u32),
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
        self.sums.fill(&s.heights, s.cols as usize, s.rows as usize);
        let grid = (s.cols, s.rows);
        water_mesh::vertex_heights(&mut self.vertex_heights, &self.sums, grid, self.mesh, 1);
        self.specialise(prelude(s, sky, pool))?;
        let (_, program, u) = self.program.as_ref().expect("made just above");
        let h = s.cell_size;
        let (mx, mz) = self.mesh;
        let first = [s.origin[0] + 0.5 * h, s.origin[1] + 0.5 * h];
        let span = [(s.cols - 1) as f32 * h, (s.rows - 1) as f32 * h];
        let place = Placement {
            mesh: self.mesh,
            first,
            span,
            grid,
            cell: h,
        };
        let level = water_mesh::choose(
            &self.levels,
            &self.vertex_heights,
            &mut self.coarse_heights,
            &self.sums,
            &place,
            camera,
            viewport,
        );
        let heights = match level.step {
            1 => &self.vertex_heights,
            _ => &self.coarse_heights,
        };
        upload(
            self.textures,
            (heights, (mx + 1, mz + 1)),
            (&self.slopes, (s.cols, s.rows)),
        );
        unsafe {
            gl::UseProgram(program.id);
            gl::Uniform1i(u.heights, 0);
            gl::Uniform1i(u.slopes, 1);
            gl::UniformMatrix4fv(u.mvp, 1, gl::FALSE, camera.mvp().as_ref().as_ptr());
            gl::Uniform2i(u.mesh, self.mesh.0 as i32, self.mesh.1 as i32);
            gl::Uniform2f(u.first, first[0], first[1]);
            gl::Uniform2f(u.span, span[0], span[1]);
            gl::Uniform2f(u.texel, 1.0 / s.cols as f32, 1.0 / s.rows as f32);
            gl::Uniform3fv(u.eye, 1, camera.eye.as_ptr());
            gl::Enable(gl::DEPTH_TEST);
            gl::DepthMask(gl::TRUE);
            gl::BindVertexArray(self.vao);
            gl::DrawElements(
                gl::TRIANGLES,
                level.count as i32,
                gl::UNSIGNED_INT,
                (level.first * size_of::<u32>()) as *const _,
            );
            gl::BindVertexArray(0);
        }
        Ok(1)
    }
}

/// This frame's mean heights per mesh vertex into texture unit 0 and slopes per cell into
/// unit 1 (`textures`, allocated at these sizes by `build`), each with its size in texels.
fn upload(
    textures: [GLuint; 2],
    (heights, mesh): (&[f32], (u32, u32)),
    (slopes, grid): (&[[f32; 2]], (u32, u32)),
) {
    let uploads = [
        (textures[0], gl::RED, mesh, heights.as_ptr() as *const _),
        (textures[1], gl::RG, grid, slopes.as_ptr() as *const _),
    ];
    unsafe {
        gl::PixelStorei(gl::UNPACK_ALIGNMENT, 4);
        for (unit, (texture, layout, size, data)) in uploads.into_iter().enumerate() {
            gl::ActiveTexture(gl::TEXTURE0 + unit as u32);
            gl::BindTexture(gl::TEXTURE_2D, texture);
            gl::TexSubImage2D(
                gl::TEXTURE_2D,
                0,
                0,
                0,
                size.0 as i32,
                size.1 as i32,
                layout,
                gl::FLOAT,
                data,
            );
        }
    }
}

/// Central-difference slopes per cell, with clamped edges as in the simulation (`u[−1] = u[0]`,
/// so the edge difference spans one cell, not two).
///
/// On the render thread, one pass, written so the interior of each row vectorises: 0.14–0.19 ms
/// for a 256² grid at 1280×720. Spread over rayon's workers it took 0.5–1.0 ms (surface-rain,
/// `--stats`, llvmpipe, 2 cores): the workers sleep while the frame rasterises and had to be
/// woken, onto cores the PNG encoders were using, for a job shorter than the wake-up.
fn fill_slopes(slopes: &mut Vec<[f32; 2]>, s: &SurfaceDraw) {
    let (cols, rows) = (s.cols as usize, s.rows as usize);
    slopes.resize(cols * rows, [0.0; 2]);
    let inv = 1.0 / (2.0 * s.cell_size);
    let u = &s.heights;
    for (i, out) in slopes.chunks_exact_mut(cols).enumerate() {
        let up = &u[i.saturating_sub(1) * cols..][..cols];
        let row = &u[i * cols..][..cols];
        let down = &u[(i + 1).min(rows - 1) * cols..][..cols];
        // Interior cells: both neighbours in the row exist.
        for (j, t) in out[1..cols - 1].iter_mut().enumerate() {
            *t = [(row[j + 2] - row[j]) * inv, (down[j + 1] - up[j + 1]) * inv];
        }
        // The two edge cells, each its own neighbour on the outer side.
        for j in [0, cols - 1] {
            let (l, r) = (row[j.saturating_sub(1)], row[(j + 1).min(cols - 1)]);
            out[j] = [(r - l) * inv, (down[j] - up[j]) * inv];
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(cols: u32, rows: u32) -> SurfaceDraw {
        SurfaceDraw {
            cols,
            rows,
            cell_size: 0.037,
            origin: [0.0; 2],
            heights: (0..cols * rows)
                .map(|i| ((i * 2_654_435_761) % 1000) as f32 * 1e-4 - 0.05)
                .collect(),
            colour: [0.0; 3],
            shininess: 1.0,
        }
    }

    /// The slopes as the module defines them, cell by cell with clamped neighbours: the fast
    /// fill must give the same bits.
    fn by_definition(s: &SurfaceDraw) -> Vec<[f32; 2]> {
        let (cols, rows) = (s.cols as usize, s.rows as usize);
        let at = |r: usize, c: usize| s.heights[r * cols + c];
        let inv = 1.0 / (2.0 * s.cell_size);
        let mut out = Vec::new();
        for r in 0..rows {
            for c in 0..cols {
                let (l, rt) = (at(r, c.saturating_sub(1)), at(r, (c + 1).min(cols - 1)));
                let (up, down) = (at(r.saturating_sub(1), c), at((r + 1).min(rows - 1), c));
                out.push([(rt - l) * inv, (down - up) * inv]);
            }
        }
        out
    }

    #[test]
    fn slopes_are_central_differences_with_clamped_edges() {
        for (cols, rows) in [(2, 2), (2, 5), (3, 2), (7, 5), (256, 9)] {
            let s = grid(cols, rows);
            let mut got = vec![[9.0; 2]; 3]; // reused buffers of any size are refilled
            fill_slopes(&mut got, &s);
            let want = by_definition(&s);
            assert_eq!(got.len(), want.len());
            for (i, (g, w)) in got.iter().zip(&want).enumerate() {
                assert_eq!(
                    g.map(f32::to_bits),
                    w.map(f32::to_bits),
                    "{cols}×{rows} cell {i}"
                );
            }
        }
    }
}

//! The surroundings: the sky behind everything (it replaces the clear colour) and the pool's
//! walls, rim and deck beside the water. The part of the pool under the water is not geometry:
//! the water's shader follows its refracted rays to the pool's faces (`shaders/surface.frag`).

use std::mem::{offset_of, size_of};

use gl::types::{GLint, GLuint};

use super::RenderError;
use super::shader::Program;
use super::vertex;
use crate::camera::Camera;
use crate::draw::{PoolDraw, SkyDraw};
use crate::shader_source;

/// The sky's uniforms in a program that uses `shaders/scenery.glsl`'s `sky()`.
pub struct SkyUniforms {
    zenith: GLint,
    horizon: GLint,
    ground: GLint,
    sun: GLint,
}

impl SkyUniforms {
    /// `sun_only`: the program lights by the sun but draws no sky (the pool's walls).
    pub fn new(p: &Program, sun_only: bool) -> Result<SkyUniforms, RenderError> {
        let colour = |n: &str| if sun_only { Ok(-1) } else { p.uniform(n) };
        Ok(SkyUniforms {
            zenith: colour("u_zenith")?,
            horizon: colour("u_horizon")?,
            ground: colour("u_ground")?,
            sun: p.uniform("u_sun")?,
        })
    }

    /// Set them in the program in use.
    pub fn set(&self, s: &SkyDraw) {
        unsafe {
            gl::Uniform3fv(self.zenith, 1, s.zenith.as_ptr());
            gl::Uniform3fv(self.horizon, 1, s.horizon.as_ptr());
            gl::Uniform3fv(self.ground, 1, s.ground.as_ptr());
            gl::Uniform3fv(self.sun, 1, s.sun.as_ptr());
        }
    }
}

/// The tiles' uniforms in a program that uses `shaders/scenery.glsl`'s `tiles()`.
pub struct TileUniforms {
    colour: GLint,
    grout: GLint,
    tile: GLint,
}

impl TileUniforms {
    pub fn new(p: &Program) -> Result<TileUniforms, RenderError> {
        Ok(TileUniforms {
            colour: p.uniform("u_tile_colour")?,
            grout: p.uniform("u_grout")?,
            tile: p.uniform("u_tile")?,
        })
    }

    pub fn set(&self, pool: &PoolDraw) {
        unsafe {
            gl::Uniform3fv(self.colour, 1, pool.colour.as_ptr());
            gl::Uniform3fv(self.grout, 1, pool.grout.as_ptr());
            gl::Uniform1f(self.tile, pool.tile);
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, Debug)]
struct Vertex {
    pos: [f32; 3],
    normal: [f32; 3],
}

/// The vertex attributes of `shaders/scenery.vert`, in their slots.
const ATTRIBUTES: [&str; 2] = ["a_pos", "a_normal"];

/// One kind of surface of the surroundings: its program and its run of the vertex buffer.
struct Part {
    program: Program,
    mvp: GLint,
    eye: GLint,
    sky: SkyUniforms,
    first: i32,
    count: i32,
}

impl Part {
    fn new(fragment: crate::render::shader::Source, sun_only: bool) -> Result<Part, RenderError> {
        let program =
            Program::with_attributes(shader_source!("scenery.vert"), fragment, &ATTRIBUTES)?;
        Ok(Part {
            mvp: program.uniform("u_mvp")?,
            eye: if sun_only {
                -1
            } else {
                program.uniform("u_eye")?
            },
            sky: SkyUniforms::new(&program, sun_only)?,
            program,
            first: 0,
            count: 0,
        })
    }

    /// Make the program current with the uniforms every part has.
    fn bind(&self, sky: &SkyDraw, camera: &Camera) {
        unsafe {
            gl::UseProgram(self.program.id);
            gl::UniformMatrix4fv(self.mvp, 1, gl::FALSE, camera.mvp().as_ref().as_ptr());
            gl::Uniform3fv(self.eye, 1, camera.eye.as_ptr());
        }
        self.sky.set(sky);
    }

    fn draw(&self) {
        if self.count > 0 {
            unsafe { gl::DrawArrays(gl::TRIANGLES, self.first, self.count) };
        }
    }
}

/// The sky, the ground with its deck, and the pool's walls. Every pixel outside the water is
/// drawn once: llvmpipe pays for each pixel of each layer however simple its shader (a
/// full-screen sky under the pool, depth-tested away, still cost about a third of a frame), so
/// the sky is a box round the eye standing on the ground, and the ground has a hole where the
/// pool is, instead of one layer over another.
pub struct Surroundings {
    sky: Part,
    ground: Part,
    tiles: Part,
    tile_uniforms: TileUniforms,
    deck_colour: GLint,
    deck: GLint,
    haze: GLint,
    vao: GLuint,
    vbo: GLuint,
    /// What the vertex buffer was built for.
    built: Option<(Option<PoolDraw>, [f32; 3], f32)>,
}

impl Surroundings {
    pub fn new() -> Result<Surroundings, RenderError> {
        let sky = Part::new(shader_source!("sky.frag", "scenery.glsl"), false)?;
        let ground = Part::new(shader_source!("ground.frag", "scenery.glsl"), false)?;
        let tiles = Part::new(shader_source!("tiles.frag", "scenery.glsl"), true)?;
        // The three programs share the vertex shader, its attributes bound to fixed slots.
        let (vao, vbo) = vertex::float_array(
            size_of::<Vertex>(),
            &[
                (0, 3, offset_of!(Vertex, pos)),
                (1, 3, offset_of!(Vertex, normal)),
            ],
        );
        Ok(Surroundings {
            tile_uniforms: TileUniforms::new(&tiles.program)?,
            deck_colour: ground.program.uniform("u_deck_colour")?,
            deck: ground.program.uniform("u_deck")?,
            haze: ground.program.uniform("u_haze")?,
            sky,
            ground,
            tiles,
            vao,
            vbo,
            built: None,
        })
    }

    /// Draw opaque with depth, before the water (which then hides the walls' lower parts).
    /// `far` is the camera's far plane: the sky's box stays inside it.
    pub fn draw(&mut self, sky: &SkyDraw, pool: Option<&PoolDraw>, camera: &Camera, far: f32) {
        let key = (pool.copied(), camera.eye, far);
        if self.built != Some(key) {
            let g = geometry(pool, camera.eye, far);
            let mut data = Vec::with_capacity(g.sky.len() + g.ground.len() + g.tiles.len());
            for (part, vertices) in [
                (&mut self.sky, &g.sky),
                (&mut self.ground, &g.ground),
                (&mut self.tiles, &g.tiles),
            ] {
                part.first = data.len() as i32;
                part.count = vertices.len() as i32;
                data.extend_from_slice(vertices);
            }
            unsafe {
                gl::BindBuffer(gl::ARRAY_BUFFER, self.vbo);
                gl::BufferData(
                    gl::ARRAY_BUFFER,
                    size_of_val(data.as_slice()) as isize,
                    data.as_ptr() as *const _,
                    gl::STATIC_DRAW,
                );
            }
            self.built = Some(key);
        }
        unsafe {
            gl::Enable(gl::DEPTH_TEST);
            gl::DepthMask(gl::TRUE);
            gl::BindVertexArray(self.vao);
        }
        self.sky.bind(sky, camera);
        self.sky.draw();
        if let Some(p) = pool {
            self.ground.bind(sky, camera);
            let (x0, z0) = (
                p.centre[0] - p.half[0] - p.deck,
                p.centre[1] - p.half[1] - p.deck,
            );
            let (x1, z1) = (
                p.centre[0] + p.half[0] + p.deck,
                p.centre[1] + p.half[1] + p.deck,
            );
            unsafe {
                gl::Uniform3fv(self.deck_colour, 1, p.deck_colour.as_ptr());
                gl::Uniform4f(self.deck, x0, z0, x1, z1);
                gl::Uniform1f(self.haze, HAZE * far);
            }
            self.ground.draw();
            self.tiles.bind(sky, camera);
            self.tile_uniforms.set(p);
            self.tiles.draw();
        }
        unsafe { gl::BindVertexArray(0) };
    }

    /// Draw calls a frame makes.
    pub fn draw_calls(pool: Option<&PoolDraw>) -> u64 {
        if pool.is_some() { 3 } else { 1 }
    }
}

impl Drop for Surroundings {
    fn drop(&mut self) {
        unsafe {
            gl::DeleteBuffers(1, &self.vbo);
            gl::DeleteVertexArrays(1, &self.vao);
        }
    }
}

/// Half the side of the sky's box, as a share of the far plane: its corners (√3 × that away)
/// stay inside it.
const SKY_BOX: f32 = 0.55;

/// The ground is half sky at this share of the far plane away.
const HAZE: f32 = 0.08;

struct Geometry {
    sky: Vec<Vertex>,
    ground: Vec<Vertex>,
    tiles: Vec<Vertex>,
}

/// Triangles, counter-clockwise seen from the side their normal points to. The sky's box is
/// centred on the eye; with a pool it stands on the ground at the rim's height (no floor), and
/// the ground reaches out to the box's walls round the pool's opening.
fn geometry(pool: Option<&PoolDraw>, eye: [f32; 3], far: f32) -> Geometry {
    let r = SKY_BOX * far;
    let [ex, ey, ez] = eye;
    let (bx, bz) = ([ex - r, ex + r], [ez - r, ez + r]);
    let top = ey + r;
    let floor = pool.map_or(ey - r, |p| p.level + p.rim);
    let mut g = Geometry {
        sky: Vec::new(),
        ground: Vec::new(),
        tiles: Vec::new(),
    };
    // The sky's box, seen from inside.
    walls(&mut g.sky, bx, bz, [floor, top]);
    level(&mut g.sky, bx, bz, top, -1.0);
    let Some(p) = pool else {
        level(&mut g.sky, bx, bz, floor, 1.0);
        return g;
    };
    let x = [p.centre[0] - p.half[0], p.centre[0] + p.half[0]];
    let z = [p.centre[1] - p.half[1], p.centre[1] + p.half[1]];
    let (bottom, rim) = (p.level - p.depth, p.level + p.rim);
    // The ground round the opening: the far and near strips full width, the sides between.
    // The opening is clipped to the box, so a pool larger than the box leaves no gap.
    let xc = x.map(|v| v.clamp(bx[0], bx[1]));
    let zc = z.map(|v| v.clamp(bz[0], bz[1]));
    let o = &mut g.ground;
    level(o, bx, [bz[0], zc[0]], rim, 1.0);
    level(o, bx, [zc[1], bz[1]], rim, 1.0);
    level(o, [bx[0], xc[0]], zc, rim, 1.0);
    level(o, [xc[1], bx[1]], zc, rim, 1.0);
    o.retain_degenerate_free();
    // The pool's walls, facing into it, from the bottom to the rim.
    walls(&mut g.tiles, x, z, [bottom, rim]);
    g
}

/// Two triangles of the quad `c` (corners in order round it), facing along `normal`.
fn quad(out: &mut Vec<Vertex>, c: [[f32; 3]; 4], normal: [f32; 3]) {
    for i in [0, 1, 2, 0, 2, 3] {
        out.push(Vertex { pos: c[i], normal });
    }
}

/// The four walls of the box `x` × `y` × `z` facing into it: the −z, +z, −x and +x walls, each
/// from its left end to its right end seen from inside, bottom edge first.
fn walls(out: &mut Vec<Vertex>, [x0, x1]: [f32; 2], [z0, z1]: [f32; 2], [y0, y1]: [f32; 2]) {
    for ([ax, az], [bx, bz], normal) in [
        ([x0, z0], [x1, z0], [0.0, 0.0, 1.0]),
        ([x1, z1], [x0, z1], [0.0, 0.0, -1.0]),
        ([x0, z1], [x0, z0], [1.0, 0.0, 0.0]),
        ([x1, z0], [x1, z1], [-1.0, 0.0, 0.0]),
    ] {
        let c = [[ax, y0, az], [bx, y0, bz], [bx, y1, bz], [ax, y1, az]];
        quad(out, c, normal);
    }
}

/// The level rectangle `x` × `z` at height `y`, facing up (`up` = 1) or down (−1); its corners
/// from (x0, z0), turning counter-clockwise seen from the side it faces.
fn level(out: &mut Vec<Vertex>, [x0, x1]: [f32; 2], [z0, z1]: [f32; 2], y: f32, up: f32) {
    let c = [[x0, y, z0], [x0, y, z1], [x1, y, z1], [x1, y, z0]];
    let c = if up > 0.0 {
        c
    } else {
        [c[0], c[3], c[2], c[1]]
    };
    quad(out, c, [0.0, up, 0.0]);
}

/// Drops triangles of no area (a ground strip squeezed to nothing by a pool as wide as the
/// sky's box).
trait DegenerateFree {
    fn retain_degenerate_free(&mut self);
}

impl DegenerateFree for Vec<Vertex> {
    fn retain_degenerate_free(&mut self) {
        let kept: Vec<Vertex> = self
            .chunks(3)
            .filter(|t| {
                let [a, b, c] = [t[0].pos, t[1].pos, t[2].pos].map(glam::Vec3::from);
                (b - a).cross(c - a).length() > 0.0
            })
            .flatten()
            .copied()
            .collect();
        *self = kept;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pool() -> PoolDraw {
        PoolDraw {
            centre: [0.5, -0.5],
            half: [1.0, 2.0],
            level: 0.0,
            depth: 0.3,
            rim: 0.05,
            deck: 0.6,
            tile: 0.16,
            colour: [0.5; 3],
            grout: [0.9; 3],
            deck_colour: [0.6; 3],
            clarity: 0.6,
        }
    }

    /// Every triangle turns its front (counter-clockwise side) the way its normal points.
    fn assert_facing(v: &[Vertex]) {
        for t in v.chunks(3) {
            let [a, b, c] = [t[0].pos, t[1].pos, t[2].pos].map(glam::Vec3::from);
            let n = (b - a).cross(c - a);
            assert!(n.length() > 0.0, "{t:?}");
            let dot = n.normalize().dot(glam::Vec3::from(t[0].normal));
            assert!((dot - 1.0).abs() < 1e-5, "{t:?}");
        }
    }

    #[test]
    fn every_triangle_faces_along_its_normal_and_into_the_view() {
        let eye = [0.0, 1.5, 2.5];
        for pool in [Some(pool()), None] {
            let g = geometry(pool.as_ref(), eye, 100.0);
            for part in [&g.sky, &g.ground, &g.tiles] {
                assert_facing(part);
            }
            // Seen from the eye, the sky's box and the ground show their fronts (the box from
            // inside); of the pool's walls, the near one turns its back.
            for part in [&g.sky, &g.ground] {
                for t in part.chunks(3) {
                    let to_eye = glam::Vec3::from(eye) - glam::Vec3::from(t[0].pos);
                    assert!(to_eye.dot(glam::Vec3::from(t[0].normal)) > 0.0, "{t:?}");
                }
            }
            assert_eq!(g.sky.len(), if pool.is_some() { 5 * 6 } else { 6 * 6 });
        }
    }

    #[test]
    fn the_ground_leaves_the_opening_and_the_walls_reach_from_bottom_to_rim() {
        let p = pool();
        let g = geometry(Some(&p), [0.0, 1.5, 2.5], 100.0);
        assert_eq!(g.tiles.len(), 4 * 6);
        assert!(g.tiles.iter().all(|v| v.pos[1] == -0.3 || v.pos[1] == 0.05));
        // No ground triangle has a point strictly inside the opening.
        for t in g.ground.chunks(3) {
            let c = t
                .iter()
                .fold(glam::Vec3::ZERO, |s, v| s + glam::Vec3::from(v.pos))
                / 3.0;
            assert!(
                !(c.x > -0.5 && c.x < 1.5 && c.z > -2.5 && c.z < 1.5),
                "{t:?}"
            );
        }
        // The ground covers the box's floor: its area is the box's minus the opening.
        let area: f32 = g
            .ground
            .chunks(3)
            .map(|t| {
                let [a, b, c] = [t[0].pos, t[1].pos, t[2].pos].map(glam::Vec3::from);
                0.5 * (b - a).cross(c - a).length()
            })
            .sum();
        let side = 2.0 * SKY_BOX * 100.0;
        assert!((area - (side * side - 2.0 * 4.0)).abs() < 0.5, "{area}");
    }
}

//! Draw data: what a simulation hands to the renderer. Plain, GL-free, laid out for upload.

/// One point sprite, laid out exactly as the vertex buffer expects it.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointSprite {
    /// World position, metres.
    pub pos: [f32; 3],
    /// World-space diameter, metres.
    pub size: f32,
    /// RGBA in 0..1.
    pub colour: [f32; 4],
}

/// A height-field surface: a regular grid of heights over the x–z plane, drawn as a lit mesh
/// with one vertex per cell centre.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct SurfaceDraw {
    pub cols: u32,
    pub rows: u32,
    /// Cell edge, metres.
    pub cell_size: f32,
    /// World (x, z) of the grid corner with the smallest coordinates.
    pub origin: [f32; 2],
    /// `rows × cols` heights (y, metres), row-major along x.
    pub heights: Vec<f32>,
    /// Colour of deep water, RGB 0..1: what the water shows where the pool's bottom is too far
    /// down to see, or everywhere without a pool.
    pub colour: [f32; 3],
    pub shininess: f32,
}

/// What surrounds the simulation, the same every frame: drawn before everything else and
/// reflected by the water.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenery {
    pub sky: SkyDraw,
    pub pool: Option<PoolDraw>,
    /// The fountain's basin: flat water filling the pool at its level.
    pub basin: Option<SurfaceDraw>,
    /// The camera's far plane, m: the sky's box fits inside it.
    pub far: f32,
}

/// The sky, a gradient by elevation. With `show` false the frame keeps its background colour
/// and the water reflects `horizon` alone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SkyDraw {
    pub show: bool,
    pub zenith: [f32; 3],
    pub horizon: [f32; 3],
    pub ground: [f32; 3],
    /// Unit vector towards the sun: the light of the water and the pool.
    pub sun: [f32; 3],
}

/// A tiled pool: the box `centre ± half` in x–z from `level − depth` up to `level + rim`, with a
/// deck `deck` wide round its top. The water fills it to `level` (at rest).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoolDraw {
    /// World (x, z) of the pool's centre.
    pub centre: [f32; 2],
    /// Half its inside extent along x and z, m.
    pub half: [f32; 2],
    /// The water's rest level (world y), m.
    pub level: f32,
    pub depth: f32,
    pub rim: f32,
    pub deck: f32,
    pub tile: f32,
    pub colour: [f32; 3],
    pub grout: [f32; 3],
    pub deck_colour: [f32; 3],
    /// Distance over which light in the water keeps 1/e of itself, m.
    pub clarity: f32,
}

/// A 2D liquid in the z = 0 plane: the renderer turns its particles into one body of water in
/// `domain` and draws `walls` solid around it.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct LiquidDraw {
    /// Fluid particle centres (x, y), metres.
    pub particles: Vec<[f32; 2]>,
    /// The particles' lattice spacing, metres (each stands for spacing² of fluid).
    pub spacing: f32,
    /// Radius of a particle's footprint in the density field, metres.
    pub radius: f32,
    /// The box the fluid fills [x_min, y_min, x_max, y_max]: the field covers it, and mirrors
    /// the particles at its walls so the liquid meets them flush.
    pub domain: [f32; 4],
    /// Solid rectangles [x_min, y_min, x_max, y_max] around the box.
    pub walls: Vec<[f32; 4]>,
    /// Water just under the free surface and deep below it, RGB 0..1.
    pub colour: [f32; 3],
    pub deep_colour: [f32; 3],
    /// Absorption depth below the free surface, metres.
    pub depth: f32,
    /// Free-surface highlight and wall colour, RGB 0..1.
    pub rim_colour: [f32; 3],
    pub wall_colour: [f32; 3],
}

/// Everything one frame draws. Reused between frames so its buffers are allocated once.
#[derive(Debug, Default, Clone)]
pub struct DrawData {
    pub points: Vec<PointSprite>,
    pub surface: Option<SurfaceDraw>,
    pub liquid: Option<LiquidDraw>,
}

impl DrawData {
    /// Empty the frame but keep the allocations.
    pub fn clear(&mut self) {
        self.points.clear();
        if let Some(s) = &mut self.surface {
            s.heights.clear();
        }
        if let Some(l) = &mut self.liquid {
            l.particles.clear();
            l.walls.clear();
        }
    }
}

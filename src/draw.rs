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
    /// Water colour looking straight down, RGB 0..1.
    pub colour: [f32; 3],
    /// Sky colour reflected at grazing angles, RGB 0..1.
    pub sky_colour: [f32; 3],
    /// Direction towards the light.
    pub light_dir: [f32; 3],
    pub shininess: f32,
}

/// Everything one frame draws. Reused between frames so its buffers are allocated once.
#[derive(Debug, Default, Clone)]
pub struct DrawData {
    pub points: Vec<PointSprite>,
    pub surface: Option<SurfaceDraw>,
}

impl DrawData {
    /// Empty the frame but keep the allocations.
    pub fn clear(&mut self) {
        self.points.clear();
        if let Some(s) = &mut self.surface {
            s.heights.clear();
        }
    }
}

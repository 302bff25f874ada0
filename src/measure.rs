//! Measurements: what a simulation hands to the diagnostics sinks for each written frame
//! (`--metrics`, `--export-particles`). Plain numbers and slices, as [`crate::draw::DrawData`] is
//! for the renderer, so the sinks in [`crate::output`] never see a simulation.

/// One `--metrics` line: the frame's time and particle count, then the simulation's own keys in
/// the order it gives them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Metrics {
    /// Simulated seconds shown by the frame.
    pub time: f64,
    /// Particles alive.
    pub particles: u64,
    /// Scene-specific values (SPH: substeps, dt, …; surface: energy, volume).
    pub values: Vec<(&'static str, f64)>,
}

/// SPH particle state in SI units, one entry per particle in each slice.
#[derive(Debug, Clone, Copy)]
pub struct ParticleFields<'a> {
    pub pos: Vectors<'a>,
    pub vel: Vectors<'a>,
    pub density: &'a [f64],
    pub pressure: &'a [f64],
}

impl ParticleFields<'_> {
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pos.len() == 0
    }

    /// 2 or 3.
    pub fn dims(&self) -> usize {
        self.pos.dims()
    }
}

/// One vector per particle, of a 2D or a 3D scene.
#[derive(Debug, Clone, Copy)]
pub enum Vectors<'a> {
    D2(&'a [glam::DVec2]),
    D3(&'a [glam::DVec3]),
}

impl Vectors<'_> {
    pub fn len(&self) -> usize {
        match self {
            Vectors::D2(v) => v.len(),
            Vectors::D3(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn dims(&self) -> usize {
        match self {
            Vectors::D2(_) => 2,
            Vectors::D3(_) => 3,
        }
    }

    /// The i-th vector's components, z = 0 in 2D.
    pub fn get(&self, i: usize) -> [f64; 3] {
        match self {
            Vectors::D2(v) => [v[i].x, v[i].y, 0.0],
            Vectors::D3(v) => v[i].to_array(),
        }
    }
}

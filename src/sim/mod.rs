//! The simulations. Plain Rust, no GL, no files: deterministic for a scene and its seed.

pub mod fountain;
pub mod heightfield;
pub mod particles;
pub mod rng;
pub mod sph;
pub mod waves;

use crate::draw::DrawData;
use crate::scene::{Scene, SceneError};

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("simulation blew up at t = {time:.4} s: {what}; {fix}")]
    BlowUp {
        time: f64,
        what: String,
        fix: String,
    },
}

/// Work a simulation has done: what the `--stats` flag and the "skip what a scene does not need"
/// tests read.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Counters {
    pub steps: u64,
    /// Particles alive now.
    pub particles: u64,
    /// Particle updates done so far.
    pub particle_steps: u64,
    pub born: u64,
    pub died: u64,
    /// Cells of the height field (0: the scene has none and none was built).
    pub surface_cells: u64,
    /// Surface cell updates done so far (substeps × cells).
    pub cells_updated: u64,
    /// Cells touched by stroke and splash brushes.
    pub brush_cells: u64,
    /// Rain drops that reached the water.
    pub drops_hit: u64,
    /// SPH substeps taken (adaptive, within steps).
    pub substeps: u64,
    /// Neighbour-grid builds.
    pub neighbour_searches: u64,
}

pub trait Simulation: Send {
    /// Advance one physics step.
    fn step(&mut self) -> Result<(), SimError>;
    /// Simulated seconds since the start.
    fn time(&self) -> f64;
    /// Append this state's primitives to `out`.
    fn draw(&self, out: &mut DrawData);
    fn counters(&self) -> Counters;
    /// Checks once per output frame (blow-up guards); an error stops the run before the frame
    /// is drawn.
    fn end_frame(&mut self) -> Result<(), SimError> {
        Ok(())
    }
    /// Scene-specific per-frame diagnostics for `--metrics` (beside frame, time, particles).
    fn metrics(&self) -> Vec<(&'static str, f64)> {
        Vec::new()
    }
    /// The fluid particles' state for `--export-particles`; `None` if the simulation has no
    /// such particles.
    fn particle_fields(&self) -> Option<ParticleFields<'_>> {
        None
    }
}

/// SPH particle state in SI units, one entry per particle in each slice.
#[derive(Debug, Clone, Copy)]
pub struct ParticleFields<'a> {
    pub pos: &'a [glam::DVec2],
    pub vel: &'a [glam::DVec2],
    pub density: &'a [f64],
    pub pressure: &'a [f64],
}

/// The simulation a scene names, and nothing else.
pub fn build(scene: &Scene) -> Result<Box<dyn Simulation>, SceneError> {
    match (&scene.fountain, &scene.surface, &scene.sph) {
        (Some(f), _, _) => Ok(Box::new(fountain::Fountain::new(f))),
        (None, Some(_), _) => Ok(Box::new(waves::Waves::new(scene)?)),
        (None, None, Some(s)) => Ok(Box::new(sph::SphSim::new(s))),
        (None, None, None) => Err(SceneError::Invalid {
            origin: format!("scene `{}`", scene.name),
            key: "fountain".into(),
            problem:
                "is missing: a scene needs one simulation table ([fountain], [surface] or [sph])"
                    .into(),
        }),
    }
}

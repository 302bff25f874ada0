//! The simulations. Plain Rust, no GL, no files: deterministic for a scene and its seed.

pub mod fountain;
pub mod particles;
pub mod rng;

use crate::draw::DrawData;
use crate::scene::Scene;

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
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counters {
    pub steps: u64,
    /// Particles alive now.
    pub particles: u64,
    /// Particle updates done so far.
    pub particle_steps: u64,
    pub born: u64,
    pub died: u64,
}

pub trait Simulation: Send {
    /// Advance one physics step.
    fn step(&mut self) -> Result<(), SimError>;
    /// Simulated seconds since the start.
    fn time(&self) -> f64;
    /// Append this state's primitives to `out`.
    fn draw(&self, out: &mut DrawData);
    fn counters(&self) -> Counters;
}

/// The simulations a scene names, and nothing else. `None` when it names none (which
/// `Scene::validate` refuses).
pub fn build(scene: &Scene) -> Option<Box<dyn Simulation>> {
    let f = scene.fountain.as_ref()?;
    Some(Box::new(fountain::Fountain::new(f)))
}

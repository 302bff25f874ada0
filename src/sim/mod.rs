//! The simulations. Plain Rust, no GL, no files: deterministic for a scene and its seed.

pub mod fountain;
pub mod particles;
pub mod rng;
pub mod sph;
pub mod surface;

use crate::draw::DrawData;
use crate::measure::Metrics;
pub use crate::measure::ParticleFields;
use crate::scene::{Scene, SceneError, SimConfig};

/// A request to stop, checked between the substeps of a long step, so a frame that would take
/// minutes (a tiny fixed step, a huge substep count) ends at once. Plain Rust: the simulation never
/// sees a signal, only this flag, which never changes what it computes.
#[derive(Debug, Clone, Default)]
pub struct Interrupt(Option<std::sync::Arc<std::sync::atomic::AtomicBool>>);

impl Interrupt {
    pub fn new(flag: std::sync::Arc<std::sync::atomic::AtomicBool>) -> Interrupt {
        Interrupt(Some(flag))
    }

    pub fn requested(&self) -> bool {
        self.0
            .as_ref()
            .is_some_and(|f| f.load(std::sync::atomic::Ordering::Relaxed))
    }
}

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("stopped at t = {time:.4} s by a stop request")]
    Interrupted { time: f64 },
    #[error("simulation blew up at t = {time:.4} s: {what}; {fix}")]
    BlowUp {
        time: f64,
        what: String,
        fix: String,
    },
    /// A step needed more substeps than `key` allows, with the fluid still sound: told apart
    /// from a blow-up, since the fix is the limit, not the physics.
    #[error(
        "at t = {time:.4} s a step needed more than {key} = {max} substeps (about {:.0} at the substep of {dt:.3e} s it had reached), with the fluid still sound: raise {key} to at least {:.0}, or lower sph.dt so each step needs fewer",
        needed,
        needed
    )]
    TooManySubsteps {
        time: f64,
        key: &'static str,
        max: u64,
        /// The substeps the step would take at its latest substep size.
        needed: f64,
        dt: f64,
    },
}

/// Why a saved state could not be restored into a simulation.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct StateError(pub String);

/// A state as bytes (postcard: floats bit for bit, little-endian, compact).
pub(crate) fn encode<T: serde::Serialize>(state: &T) -> Vec<u8> {
    // Serialising plain structs of numbers and vectors into memory has no failure mode.
    postcard::to_stdvec(state).expect("serialising a simulation state into memory")
}

pub(crate) fn decode<'a, T: serde::Deserialize<'a>>(bytes: &'a [u8]) -> Result<T, StateError> {
    postcard::from_bytes(bytes)
        .map_err(|e| StateError(format!("the saved state does not decode: {e}")))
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
    /// Honour `interrupt` between the substeps of a step (simulations whose steps are short
    /// need not).
    fn set_interrupt(&mut self, _interrupt: Interrupt) {}
    /// Checks once per output frame (blow-up guards); an error stops the run before the frame
    /// is drawn.
    fn end_frame(&mut self) -> Result<(), SimError> {
        Ok(())
    }
    /// Scene-specific per-frame diagnostics for `--metrics` (beside frame, time, particles).
    fn metrics(&self) -> Vec<(&'static str, f64)> {
        Vec::new()
    }
    /// This state's `--metrics` line: time, particles and the scene's own values.
    fn measure(&self) -> Metrics {
        Metrics {
            time: self.time(),
            particles: self.counters().particles,
            values: self.metrics(),
        }
    }
    /// The fluid particles' state for `--export-particles`; `None` if the simulation has no
    /// such particles.
    fn particle_fields(&self) -> Option<ParticleFields<'_>> {
        None
    }
    /// Everything that changes as the simulation runs (what a checkpoint holds): loaded into a
    /// simulation built from the same scene, it continues bit for bit as the saved one would.
    fn save_state(&self) -> Vec<u8>;
    /// Restore what `save_state` wrote (from a simulation of the same scene).
    fn load_state(&mut self, bytes: &[u8]) -> Result<(), StateError>;
}

/// The simulation a scene names, and nothing else. It fails only on a wave scene whose stroke
/// points miss the water, which needs the camera to tell.
pub fn build(scene: &Scene) -> Result<Box<dyn Simulation>, SceneError> {
    Ok(match &scene.sim {
        SimConfig::Fountain(f) => Box::new(fountain::Fountain::new(f)),
        SimConfig::Surface { surface, rain } => {
            Box::new(surface::Surface::new(scene, surface, rain.as_ref())?)
        }
        SimConfig::Sph(s) => sph::build(s),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Step `frames` frames of `scene`'s simulation.
    fn run(sim: &mut dyn Simulation, scene: &Scene, frames: u32) {
        for _ in 0..frames {
            for _ in 0..scene.output.steps_per_frame {
                sim.step().unwrap();
            }
            sim.end_frame().unwrap();
        }
    }

    /// Saved midway and restored into a fresh simulation of the same scene, every built-in scene
    /// ends in exactly the state of the run that never stopped (its saved bytes and its draw
    /// data). The emitter is stopped while it still emits; surface-rain has drops in flight.
    #[test]
    fn a_restored_state_continues_bit_for_bit() {
        for (name, _, _) in crate::scene::BUILTIN {
            let scene = Scene::load(name).unwrap();
            let (before, after) = match *name {
                n if n.starts_with("sph") => (12, 6),
                _ => (30, 20),
            };
            let mut whole = build(&scene).unwrap();
            run(whole.as_mut(), &scene, before);
            let saved = whole.save_state();
            run(whole.as_mut(), &scene, after);

            let mut resumed = build(&scene).unwrap();
            resumed.load_state(&saved).unwrap();
            assert_eq!(resumed.save_state(), saved, "{name}: state round trip");
            run(resumed.as_mut(), &scene, after);
            assert_eq!(resumed.time(), whole.time(), "{name}");
            assert_eq!(resumed.counters(), whole.counters(), "{name}");
            assert!(
                resumed.save_state() == whole.save_state(),
                "{name}: final state"
            );
            let (mut a, mut b) = (DrawData::default(), DrawData::default());
            whole.draw(&mut a);
            resumed.draw(&mut b);
            assert_eq!(format!("{a:?}"), format!("{b:?}"), "{name}: draw data");
        }
    }

    #[test]
    fn a_state_from_another_scene_or_garbage_is_refused() {
        let fountain = Scene::load("fountain").unwrap();
        let drop = Scene::load("surface-drop").unwrap();
        let rain = Scene::load("surface-rain").unwrap();
        let mut sim = build(&drop).unwrap();
        let e = sim
            .load_state(&build(&rain).unwrap().save_state())
            .unwrap_err();
        assert!(e.to_string().contains("not this scene"), "{e}");
        let e = sim.load_state(&[1, 2, 3]).unwrap_err();
        assert!(e.to_string().contains("does not decode"), "{e}");
        let mut f = build(&fountain).unwrap();
        assert!(f.load_state(&sim.save_state()).is_err());
    }
}

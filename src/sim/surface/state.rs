//! A surface run's checkpoint: what it saves, and the checks a restored state passes before
//! it replaces the running one.

use super::{HeightField, Surface};
use crate::sim::particles::ParticleSystem;
use crate::sim::rng::SimRng;
use crate::sim::{StateError, decode, encode};

/// What changes as a wave scene runs: the surface, the pointers' last cells, the rain and the
/// guard's reference energy.
#[derive(serde::Serialize, serde::Deserialize)]
struct SurfaceState {
    field: HeightField,
    steps: u64,
    stroke_last: Vec<Option<(i64, i64)>>,
    rain: Option<(ParticleSystem, SimRng, f64)>,
    energy_ref: f64,
    energy: f64,
    input_since_check: bool,
    brush_cells: u64,
    drops_hit: u64,
}

impl Surface {
    /// A restored state checked against this scene as a scene file is: the same grid and
    /// strokes, values the run could have reached (`HeightField::check_like`), pointers on
    /// their strokes' paths, drops as many and as near as the rain's flight allows.
    fn check_state(&self, s: &SurfaceState) -> Result<(), StateError> {
        if s.stroke_last.len() != self.strokes.len() || s.rain.is_some() != self.rain.is_some() {
            return Err(StateError(format!(
                "the saved surface ({} strokes, rain: {}) is not this scene's ({}, {})",
                s.stroke_last.len(),
                s.rain.is_some(),
                self.strokes.len(),
                self.rain.is_some()
            )));
        }
        s.field.check_like(&self.field).map_err(StateError)?;
        for (i, (stroke, last)) in self.strokes.iter().zip(&s.stroke_last).enumerate() {
            stroke.check_last(i, *last)?;
        }
        if let (Some(rain), Some((system, _, carry))) = (&self.rain, &s.rain) {
            system
                .check_like(&rain.system, rain.most_alive, rain.reach)
                .map_err(|e| StateError(format!("rain: {e}")))?;
            if !(0.0..1.0).contains(carry) {
                return Err(StateError(format!(
                    "the saved rain carries {carry:?} drops; a run carries less than one"
                )));
            }
        }
        for (name, e) in [("energy", s.energy), ("reference energy", s.energy_ref)] {
            if !e.is_finite() {
                return Err(StateError(format!(
                    "the saved surface {name} is {e:?}; a run keeps it finite"
                )));
            }
        }
        Ok(())
    }

    /// The state `Simulation::save_state` writes.
    pub(super) fn state_bytes(&self) -> Vec<u8> {
        encode(&SurfaceState {
            field: self.field.clone(),
            steps: self.steps,
            stroke_last: self.strokes.iter().map(|s| s.last).collect(),
            rain: self
                .rain
                .as_ref()
                .map(|r| (r.system.clone(), r.rng.clone(), r.carry)),
            energy_ref: self.energy_ref,
            energy: self.energy,
            input_since_check: self.input_since_check,
            brush_cells: self.brush_cells,
            drops_hit: self.drops_hit,
        })
    }

    /// A saved state in place of this run's, once it passes `check_state`.
    pub(super) fn restore(&mut self, bytes: &[u8]) -> Result<(), StateError> {
        let s: SurfaceState = decode(bytes)?;
        self.check_state(&s)?;
        self.field = s.field;
        self.steps = s.steps;
        for (stroke, last) in self.strokes.iter_mut().zip(s.stroke_last) {
            stroke.last = last;
        }
        if let (Some(rain), Some((system, rng, carry))) = (&mut self.rain, s.rain) {
            rain.system = system;
            rain.rng = rng;
            rain.carry = carry;
        }
        self.energy_ref = s.energy_ref;
        self.energy = s.energy;
        self.input_since_check = s.input_since_check;
        self.brush_cells = s.brush_cells;
        self.drops_hit = s.drops_hit;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::super::testing::{BASE, scene, waves};
    use super::*;
    use crate::sim::Simulation;
    use crate::sim::particles::Particle;

    /// A state edited after it was saved is refused naming what is wrong, never run.
    #[test]
    fn a_restored_state_is_checked_against_the_scene() {
        let text = format!(
            "{BASE}[[surface.strokes]]\npoints = [[0.3, 0.5], [0.6, 0.7]]\nstart = 0.0\nduration = 0.5\n[rain]\nrate = 200.0\nheight = 0.3\n"
        );
        let s = scene(&text);
        let mut w = waves(&s).unwrap();
        (0..30).for_each(|_| w.step().unwrap());
        let saved = w.save_state();
        let load = |edit: fn(&mut SurfaceState)| {
            let mut state: SurfaceState = postcard::from_bytes(&saved).unwrap();
            edit(&mut state);
            let mut fresh = waves(&s).unwrap();
            fresh.load_state(&encode(&state)).map_err(|e| e.to_string())
        };
        load(|_| {}).unwrap();
        type Edit = fn(&mut SurfaceState);
        let cases: [(Edit, &str); 6] = [
            (
                |s| s.stroke_last[0] = Some((1 << 40, 3)),
                "surface.strokes[0]",
            ),
            (
                |s| {
                    let n = s.field.cols * s.field.rows;
                    s.field.set_state(&vec![1e30; n], None);
                },
                "height",
            ),
            (
                |s| {
                    let rain = &mut s.rain.as_mut().unwrap().0;
                    rain.spawn(Particle::new(DVec3::splat(-1e300), DVec3::ZERO, 0.01));
                },
                "rain: the saved particle",
            ),
            (|s| s.rain.as_mut().unwrap().2 = 1e300, "carries"),
            (|s| s.energy_ref = f64::NAN, "reference energy"),
            (
                |s| s.field = HeightField::with_parameters(96, 96, 0.02, 0.5, 1e-9, 1.0),
                "not this scene's",
            ),
        ];
        for (i, (edit, says)) in cases.into_iter().enumerate() {
            let e = load(edit).unwrap_err();
            assert!(e.contains(says), "case {i}: {e}");
        }
    }
}

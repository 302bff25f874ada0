//! The water surface simulation: a height field stirred by scripted strokes and rain (thesis
//! ch. 5), stepped, guarded against blow-ups and drawn. The field itself (the wave equation on a
//! grid) is [`HeightField`]; the strokes, the rain and the checkpoint live in their own modules.
//!
//! Each step: apply the strokes' brushes for the stretch the pointer covers in this step, update
//! the surface, then move the rain and let drops that reached the water splash. Only what the
//! scene names exists: no particle system without `[rain]`, no stroke work without strokes.

mod heightfield;
mod rain;
mod state;
mod strokes;

use super::particles::ParticleSystem;
use super::{Counters, SimError, Simulation, StateError};
use crate::camera::Camera;
use crate::draw::{DrawData, PointSprite, SurfaceDraw};
use crate::scene::{self, Scene, SceneError};
pub use heightfield::{HeightField, standing_mode};
use rain::Rain;
pub use strokes::line_cells;
use strokes::{StrokePath, check_brush_work};

/// Energy may grow by this factor between two checks without input before the run is stopped
/// (undamped leapfrog energy is constant to round-off; an instability grows exponentially).
const ENERGY_GROWTH_LIMIT: f64 = 1.5;

pub struct Surface {
    field: HeightField,
    cfg: scene::Surface,
    dt: f64,
    steps: u64,
    strokes: Vec<StrokePath>,
    rain: Option<Rain>,
    /// Energy at the last check, or after the last input.
    energy_ref: f64,
    /// The energy the last check measured (what `--metrics` reports, not computed twice).
    energy: f64,
    input_since_check: bool,
    brush_cells: u64,
    drops_hit: u64,
}

impl Surface {
    /// The water of `surface` with `rain` on it; `scene` gives the camera and frame size the
    /// strokes' screen points are aimed with.
    pub fn new(
        scene: &Scene,
        surface: &scene::Surface,
        rain: Option<&scene::Rain>,
    ) -> Result<Surface, SceneError> {
        let cfg = surface.clone();
        let field = HeightField::new(&cfg);
        let camera = Camera::new(&scene.camera, scene.output.width, scene.output.height);
        let strokes = cfg
            .strokes
            .iter()
            .enumerate()
            .map(|(i, s)| StrokePath::new(i, s, &camera, scene, &field))
            .collect::<Result<Vec<_>, _>>()?;
        check_brush_work(&strokes, &cfg, scene)?;
        let rain = rain.map(|r| Rain::new(r, &cfg, &field));
        let energy_ref = field.energy();
        Ok(Surface {
            field,
            dt: cfg.dt,
            cfg,
            steps: 0,
            strokes,
            rain,
            energy_ref,
            energy: energy_ref,
            input_since_check: false,
            brush_cells: 0,
            drops_hit: 0,
        })
    }

    pub fn field(&self) -> &HeightField {
        &self.field
    }

    /// Drops in the air, if the scene has rain.
    pub fn rain_particles(&self) -> Option<&ParticleSystem> {
        self.rain.as_ref().map(|r| &r.system)
    }

    fn apply_strokes(&mut self) {
        let (t0, t1) = (self.time(), self.time() + self.dt);
        for stroke in &mut self.strokes {
            let Some(cells) = stroke.cells_between(t0, t1) else {
                continue;
            };
            for (row, col) in cells {
                self.brush_cells +=
                    self.field
                        .apply_brush(row as f64, col as f64, stroke.strength, stroke.radius);
            }
            self.input_since_check = true;
        }
    }
}

impl Simulation for Surface {
    fn save_state(&self) -> Vec<u8> {
        self.state_bytes()
    }

    fn load_state(&mut self, bytes: &[u8]) -> Result<(), StateError> {
        self.restore(bytes)
    }

    fn step(&mut self) -> Result<(), SimError> {
        if !self.strokes.is_empty() {
            self.apply_strokes();
        }
        self.field.step();
        // Drops move after the surface, so at the end of a step (when frames are drawn) no
        // live drop is below the water; their splashes act from the next step on.
        if let Some(rain) = &mut self.rain {
            let splashes = rain.step(self.dt, &self.field);
            for s in &splashes {
                self.brush_cells += self
                    .field
                    .apply_brush(s.row, s.col, s.strength, rain.radius);
            }
            self.drops_hit += splashes.len() as u64;
            self.input_since_check |= !splashes.is_empty();
        }
        self.steps += 1;
        Ok(())
    }

    /// The blow-up guard, once per output frame: heights must stay finite and within the linear
    /// model's reach (under half the basin's smaller side), and, without input, the energy must
    /// not grow.
    fn end_frame(&mut self) -> Result<(), SimError> {
        let e = self.field.energy();
        self.energy = e;
        let fix = format!(
            "lower surface.dt (Courant number c·dt/h is {:.3}; the limit is 0.7071), \
             surface.wave_speed or the stroke/rain strengths",
            self.field.courant()
        );
        // A NaN or infinite height or velocity makes the energy NaN or infinite too.
        if !e.is_finite() {
            return Err(SimError::BlowUp {
                time: self.time(),
                what: format!("a height became NaN or infinite by step {}", self.steps),
                fix,
            });
        }
        if self.input_since_check {
            self.energy_ref = self.energy_ref.max(e.abs());
            self.input_since_check = false;
        } else if e.abs() > ENERGY_GROWTH_LIMIT * self.energy_ref + 1e-30 {
            return Err(SimError::BlowUp {
                time: self.time(),
                what: format!(
                    "the surface energy grew from {:.3e} to {:.3e} without input by step {}",
                    self.energy_ref, e, self.steps
                ),
                fix,
            });
        } else {
            // Damping lowers the reference, so a later growth is measured from where it starts.
            self.energy_ref = e.abs();
        }
        // Input may add energy without bound (a strong enough rain keeps pumping); the height
        // field is a small-amplitude model, so waves as tall as the basin are garbage frames.
        let f = &self.field;
        let reach = f.reach();
        let tallest = f.heights().iter().fold(0.0f32, |m, &u| m.max(u.abs())) as f64;
        if tallest > reach {
            return Err(SimError::BlowUp {
                time: self.time(),
                what: format!(
                    "a wave {tallest:.3} m high by step {}, over half the basin's smaller side \
                     ({reach:.3} m), beyond what a height field models",
                    self.steps
                ),
                fix: format!(
                    "lower rain.impact or rain.rate, the stroke strengths (surface.strokes) or \
                     the initial amplitude, or use more or larger cells (surface.cols, \
                     surface.cell_size); or {fix}"
                ),
            });
        }
        Ok(())
    }

    fn time(&self) -> f64 {
        self.steps as f64 * self.dt
    }

    fn draw(&self, out: &mut DrawData) {
        let f = &self.field;
        let s = out.surface.get_or_insert_with(SurfaceDraw::default);
        s.cols = f.cols as u32;
        s.rows = f.rows as u32;
        s.cell_size = f.h as f32;
        s.origin = [f.origin[0] as f32, f.origin[1] as f32];
        s.heights.clear();
        s.heights.extend_from_slice(f.heights());
        s.colour = self.cfg.colour;
        s.shininess = self.cfg.shininess;
        if let Some(rain) = &self.rain {
            let colour = rain.colour;
            out.points
                .extend(rain.system.particles().iter().map(|p| PointSprite {
                    pos: p.pos.as_vec3().to_array(),
                    size: p.size,
                    colour,
                }));
        }
    }

    fn counters(&self) -> Counters {
        let rain = self.rain.as_ref().map(|r| &r.system);
        Counters {
            steps: self.steps,
            particles: rain.map_or(0, |r| r.len() as u64),
            particle_steps: rain.map_or(0, |r| r.steps_done),
            born: rain.map_or(0, |r| r.born),
            died: rain.map_or(0, |r| r.died),
            surface_cells: (self.field.cols * self.field.rows) as u64,
            cells_updated: self.field.cells_updated,
            brush_cells: self.brush_cells,
            drops_hit: self.drops_hit,
            ..Default::default()
        }
    }

    fn metrics(&self) -> Vec<(&'static str, f64)> {
        vec![("energy", self.energy), ("volume", self.field.volume())]
    }
}

#[cfg(test)]
mod testing {
    //! The scenes the surface's tests run.

    use super::Surface;
    use crate::scene::{Scene, SceneError};

    pub(super) fn scene(text: &str) -> Scene {
        Scene::from_toml(text, "test.toml", "test").unwrap()
    }

    /// The waves of a wave scene.
    pub(super) fn waves(s: &Scene) -> Result<Surface, SceneError> {
        Surface::new(s, s.surface().expect("a wave scene"), s.rain())
    }

    pub(super) const BASE: &str = "[output]\nwidth = 320\nheight = 180\n[camera]\neye = [0.0, 1.55, 2.25]\nlook_at = [0.0, -0.25, -0.15]\n[surface]\ncols = 96\nrows = 96\ncell_size = 0.02\n";

    /// `BASE` with a camera looking level, so the horizon crosses the middle of the screen.
    pub(super) fn level(strokes: &str) -> String {
        let base = BASE.replace(
            "look_at = [0.0, -0.25, -0.15]",
            "look_at = [0.0, 1.55, 0.0]",
        );
        format!("{base}{strokes}")
    }
}

#[cfg(test)]
mod tests {
    use super::testing::{BASE, scene, waves};
    use super::*;
    use crate::scene::Initial;

    #[test]
    fn a_scene_without_rain_or_strokes_runs_neither() {
        let mut w = waves(&scene(BASE)).unwrap();
        for _ in 0..20 {
            w.step().unwrap();
        }
        assert!(
            w.rain_particles().is_none(),
            "no particle system without [rain]"
        );
        let c = w.counters();
        assert_eq!((c.brush_cells, c.particles, c.particle_steps), (0, 0, 0));
        assert_eq!(c.cells_updated, 20 * 96 * 96);
    }

    #[test]
    fn strokes_and_rain_conserve_volume() {
        let text = format!(
            "{BASE}[[surface.strokes]]\npoints = [[0.3, 0.5], [0.6, 0.7], [0.4, 0.8]]\nstart = 0.05\nduration = 0.5\n[rain]\nrate = 200.0\nheight = 0.3\n"
        );
        let mut w = waves(&scene(&text)).unwrap();
        let v0 = w.field().volume();
        for _ in 0..150 {
            w.step().unwrap();
        }
        let c = w.counters();
        assert!(c.drops_hit > 20 && c.brush_cells > 1000, "{c:?}");
        let f = w.field();
        let displaced: f64 = f.heights().iter().map(|&u| u.abs() as f64).sum::<f64>() * f.h * f.h;
        let error = (f.volume() - v0).abs() / displaced;
        assert!(
            error < 1e-4,
            "volume changed by {error:e} of the displaced volume"
        );
        assert!(f.energy() > 0.0);
    }

    #[test]
    fn a_blow_up_stops_the_run_with_the_step_and_the_fix() {
        // Bypass validation (as a scene built in code could): r = 0.9 is unstable.
        let mut s = scene(BASE);
        let surface = s.surface_mut().unwrap();
        surface.dt = 0.9 * surface.cell_size / surface.wave_speed;
        surface.initial = Initial::Drops {
            count: 3,
            amplitude: 0.01,
            width: 0.05,
            seed: 2,
        };
        let mut w = waves(&s).unwrap();
        let err = (0..500)
            .find_map(|_| {
                (0..2).for_each(|_| w.step().unwrap());
                w.end_frame().err()
            })
            .expect("the instability must be caught");
        let msg = err.to_string();
        assert!(
            msg.contains("step") && msg.contains("surface.dt") && msg.contains("0.900"),
            "{msg}"
        );
    }

    #[test]
    fn a_stable_run_never_trips_the_guard() {
        let text = format!(
            "{BASE}[surface.initial]\nshape = \"drops\"\ncount = 5\namplitude = 0.02\nwidth = 0.04\n[[surface.strokes]]\npoints = [[0.3, 0.5], [0.7, 0.6]]\n"
        );
        let mut w = waves(&scene(&text)).unwrap();
        for _ in 0..400 {
            w.step().unwrap();
            w.step().unwrap();
            w.end_frame().unwrap();
        }
    }
}

//! Scene files: typed, validated configuration.
//!
//! A scene is a TOML document with one table per concern (`[output]`, `[camera]`, in `view`) and
//! one per simulation (`[fountain]`, `[surface]` with `[rain]`, `[sph]`, each in its module beside
//! its checks). Unknown keys are refused by serde; the document is then turned into a [`Scene`]
//! whose [`SimConfig`] holds exactly one simulation, and `Scene::validate` checks every value, so
//! nothing downstream has to re-check a size, guard against a NaN, or ask which tables are
//! there. Every key, its unit and its default is documented in `scenes/README.md`; the
//! `Default` impls are the single source of those defaults.
//!
//! This module holds the [`Scene`] itself: its simulation, its validation and its seed; `load`
//! reads one, `file` is the document's shape, `error` what goes wrong.

mod error;
mod file;
mod flight;
mod fountain;
mod liquid;
mod load;
mod look;
mod overrides;
mod shape;
mod sph;
mod surface;
mod validate;
mod view;

use serde::Serialize;

pub use error::SceneError;
use file::SceneFile;
pub use flight::{Flight, Launch, MAX_LIVE_PARTICLES, MAX_REACH};
pub use fountain::{Fountain, Layer, MAX_LAYERS};
pub use liquid::{FOAM_SPEED_FRACTION, Liquid, Look};
pub use load::{BUILTIN, MAX_SCENE_BYTES, RENAMED};
pub use look::{MAX_POOL_SIZE, Pool, Sky};
pub use sph::{
    ColourBy, Emitter, GRID_REACH, KernelSet, MAX_BLOCKS, MAX_GRID_CELLS, MAX_PARTICLES,
    MAX_WALL_PARTICLES, SolverKind, Sph, SphBox, SphLayout, StateEquation, WallRule, block_lattice,
    grid_dims,
};
pub use surface::{
    COURANT_LIMIT, COURANT_TARGET, Initial, MAX_BRUSH_CELLS, MAX_SETUP_CELLS, MAX_STROKE_POINTS,
    MAX_STROKES, Rain, Stroke, Surface, brush_cells, brush_reach, bump_reach, bump_span,
};
pub use view::{Camera, MAX_EDGE, MAX_FPS, MIN_FPS, Output, PngCompression};

use validate::Validator;

/// Longest scene name: it becomes a folder name and is printed in every summary.
const MAX_NAME: usize = 200;

/// A name is printed to terminals and logs and names folders: control characters (an ANSI
/// escape) would be sent raw, and a path separator would escape `--out`.
fn validate_name(v: &mut Validator, name: &str) {
    if name.chars().count() > MAX_NAME {
        v.fail("name", &format!("must be at most {MAX_NAME} characters"));
    } else if name.chars().any(|c| c.is_control()) {
        v.fail(
            "name",
            &format!(
                "must not hold control characters such as escapes (got {})",
                name.escape_debug()
            ),
        );
    }
}

/// A scene: its view, and the one simulation it runs. The loaders hand it out validated; code
/// that edits one afterwards (a study, a property test) calls `validate` itself.
///
/// It serialises as the file's flat shape (`fountain`, `surface`, `rain`, `sph`, the absent ones
/// `null`), because `checkpoint::fingerprint` is that JSON and `checkpoint::difference` names
/// its keys (`sph.spacing`): a checkpoint written before `SimConfig` existed still matches.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(into = "SceneFile")]
pub struct Scene {
    /// Human-readable name; defaults to the file stem or built-in name.
    pub name: String,
    pub output: Output,
    pub camera: Camera,
    pub sim: SimConfig,
    /// `[sky]`: the environment of a surface or fountain scene (SPH scenes refuse the table).
    pub sky: Sky,
    /// `[pool]`: the pool round a surface scene's water, or the fountain's basin.
    pub pool: Pool,
}

/// The simulation a scene runs, with its tables.
#[derive(Debug, Clone, PartialEq)]
pub enum SimConfig {
    /// `[fountain]`: the two-layer particle fountain.
    Fountain(Fountain),
    /// `[surface]`: height-field water, with `[rain]` falling on it if the file has one.
    Surface {
        surface: Surface,
        rain: Option<Rain>,
    },
    /// `[sph]`: 2D smoothed-particle hydrodynamics in the x–y plane.
    Sph(Sph),
}

impl Scene {
    /// Check every value; the error names the key and what would be accepted.
    pub fn validate(&self, origin: &str) -> Result<(), SceneError> {
        let mut v = Validator::new(origin);
        validate_name(&mut v, &self.name);
        view::validate_output(&mut v, &self.output);
        view::validate_camera(&mut v, &self.camera);
        match &self.sim {
            SimConfig::Fountain(f) => fountain::validate_fountain(&mut v, f),
            SimConfig::Surface { surface, rain } => {
                surface::validate_surface(&mut v, surface);
                if let Some(r) = rain {
                    surface::validate_rain(&mut v, r, surface);
                }
            }
            SimConfig::Sph(s) => sph::validate_sph(&mut v, s),
        }
        if !matches!(self.sim, SimConfig::Sph(_)) {
            look::validate_sky(&mut v, &self.sky);
            let surface = matches!(self.sim, SimConfig::Surface { .. });
            look::validate_pool(&mut v, &self.pool, surface);
        }
        v.finish()
    }

    /// Give every random generator of the scene this seed (`--seed`). SPH has none: its seed is
    /// set anyway, so that validation refuses a `--seed` that could change nothing, naming it.
    pub fn set_seed(&mut self, seed: u64) {
        match &mut self.sim {
            SimConfig::Fountain(f) => f.seed = seed,
            SimConfig::Surface { surface, rain } => {
                if let Some(r) = rain {
                    r.seed = seed;
                }
                if let Initial::Drops { seed: s, .. } = &mut surface.initial {
                    *s = seed;
                }
            }
            SimConfig::Sph(s) => s.seed = seed,
        }
    }

    /// Whether the simulation draws random numbers, so a seed changes its frames: the
    /// fountain's spray, rain, random drops. SPH and a surface without them draw none.
    pub fn is_random(&self) -> bool {
        match &self.sim {
            SimConfig::Fountain(_) => true,
            SimConfig::Surface { surface, rain } => {
                rain.is_some() || matches!(surface.initial, Initial::Drops { .. })
            }
            SimConfig::Sph(_) => false,
        }
    }

    /// Non-fatal advice: settings that work but sit close to a limit.
    pub fn warnings(&self) -> Vec<String> {
        match &self.sim {
            SimConfig::Sph(s) => sph::sph_warnings(s),
            SimConfig::Fountain(_) | SimConfig::Surface { .. } => Vec::new(),
        }
    }

    // Projections for code that knows which simulation it holds (tests, benches, a study
    // editing one table); code that handles every simulation matches on `sim`.

    pub fn fountain(&self) -> Option<&Fountain> {
        match &self.sim {
            SimConfig::Fountain(f) => Some(f),
            _ => None,
        }
    }

    pub fn fountain_mut(&mut self) -> Option<&mut Fountain> {
        match &mut self.sim {
            SimConfig::Fountain(f) => Some(f),
            _ => None,
        }
    }

    pub fn surface(&self) -> Option<&Surface> {
        match &self.sim {
            SimConfig::Surface { surface, .. } => Some(surface),
            _ => None,
        }
    }

    pub fn surface_mut(&mut self) -> Option<&mut Surface> {
        match &mut self.sim {
            SimConfig::Surface { surface, .. } => Some(surface),
            _ => None,
        }
    }

    /// The rain of a wave scene that has one.
    pub fn rain(&self) -> Option<&Rain> {
        match &self.sim {
            SimConfig::Surface { rain, .. } => rain.as_ref(),
            _ => None,
        }
    }

    pub fn sph(&self) -> Option<&Sph> {
        match &self.sim {
            SimConfig::Sph(s) => Some(s),
            _ => None,
        }
    }

    pub fn sph_mut(&mut self) -> Option<&mut Sph> {
        match &mut self.sim {
            SimConfig::Sph(s) => Some(s),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use validate::testing::parse;

    #[test]
    fn seed_reaches_every_generator() {
        let mut s = parse("[surface]\n[surface.initial]\nshape = \"drops\"\ncount = 2\namplitude = 0.01\nwidth = 0.02\n[rain]\n").unwrap();
        s.set_seed(77);
        assert_eq!(s.rain().unwrap().seed, 77);
        assert!(matches!(
            s.surface().unwrap().initial,
            Initial::Drops { seed: 77, .. }
        ));
    }

    #[test]
    fn a_name_with_an_escape_or_of_a_page_is_refused() {
        let e = parse("name = \"a\\u001b[31mred\"\n[fountain]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("`name`") && e.contains("\\u{1b}"), "{e}");
        assert!(!e.contains('\u{1b}'), "{e}");
        let long = format!("name = \"{}\"\n[fountain]\n", "n".repeat(201));
        assert!(parse(&long).unwrap_err().to_string().contains("`name`"));
    }
}

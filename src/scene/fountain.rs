//! The `[fountain]` table: the two-layer particle fountain (thesis ch. 4).

use serde::{Deserialize, Serialize};

use super::flight::{Launch, MAX_LIVE_PARTICLES, MAX_REACH};
use super::validate::{Validator, count, number};

/// Most layers `fountain.layers` may list (each batch is split between them in a time that
/// grows with their square).
pub const MAX_LAYERS: usize = 1000;

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Fountain {
    /// Seed of the random generator (azimuths, speed and angle variances).
    pub seed: u64,
    /// Physics time step, seconds.
    pub dt: f64,
    /// Gravitational acceleration along −y, m/s².
    pub gravity: f64,
    /// A batch of particles is born every this many steps.
    pub batch_every: u32,
    /// Particles per batch, split between the layers in proportion to their `share`.
    pub batch_size: u32,
    /// Particles die when their height drops below this, metres (the basin's water level).
    pub floor: f64,
    /// Point sprite diameter, metres (it shrinks with distance like any object).
    pub point_size: f32,
    /// Particle colour, RGBA in 0..1 (alpha is the opacity of the disc's centre).
    pub colour: [f32; 4],
    /// The fountain's layers (the thesis: a lower, wider one and an upper, higher one).
    pub layers: Vec<Layer>,
}

impl Default for Fountain {
    fn default() -> Self {
        Self {
            seed: 1,
            dt: 0.01,
            gravity: 9.81,
            batch_every: 4,
            batch_size: 80,
            floor: 0.0,
            point_size: 0.035,
            colour: [0.25, 0.5, 1.0, 0.7],
            layers: vec![
                Layer {
                    share: 2,
                    speed: 4.2,
                    speed_variance: 0.15,
                    elevation_deg: 58.0,
                    elevation_variance_deg: 2.0,
                },
                Layer {
                    share: 1,
                    speed: 5.6,
                    speed_variance: 0.15,
                    elevation_deg: 82.0,
                    elevation_variance_deg: 2.0,
                },
            ],
        }
    }
}

impl Fountain {
    /// How the fountain throws its particles: from the origin, at the speeds and angles of its
    /// layers that get a share.
    pub fn launch(&self) -> Launch {
        let layers = self.layers.iter().filter(|l| l.share > 0);
        let (mut vy, mut vh) = ([f64::INFINITY, f64::NEG_INFINITY], 0.0f64);
        for l in layers {
            let sin = |deg: f64| deg.clamp(0.0, 90.0).to_radians().sin();
            let (slow, fast) = (l.speed - l.speed_variance, l.speed + l.speed_variance);
            vy[0] = vy[0].min(slow * sin(l.elevation_deg - l.elevation_variance_deg));
            vy[1] = vy[1].max(fast * sin(l.elevation_deg + l.elevation_variance_deg));
            vh = vh.max(fast);
        }
        Launch {
            y0: 0.0,
            spread: 0.0,
            vy,
            vh,
            gravity: self.gravity,
            floor: self.floor,
            dt: self.dt,
        }
    }

    /// Most particles alive at once: `None` if they never fall below the floor.
    pub fn most_alive(&self) -> Option<f64> {
        let per_batch = self.batch_size as f64;
        self.launch().most_alive(per_batch, self.batch_every as f64)
    }
}

#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Layer {
    /// Relative share of each batch (integer weight; 2 and 1 give the thesis's 2/3 : 1/3).
    pub share: u32,
    /// Mean launch speed, m/s.
    pub speed: f64,
    /// Launch speed varies uniformly in `speed ± speed_variance`, m/s.
    pub speed_variance: f64,
    /// Mean launch angle above the horizontal, degrees (90 = straight up).
    pub elevation_deg: f64,
    /// Launch angle varies uniformly in `elevation_deg ± elevation_variance_deg`, degrees.
    pub elevation_variance_deg: f64,
}

impl Default for Layer {
    fn default() -> Self {
        Self {
            share: 1,
            speed: 5.0,
            speed_variance: 0.1,
            elevation_deg: 75.0,
            elevation_variance_deg: 2.0,
        }
    }
}

pub(super) fn validate_fountain(v: &mut Validator, f: &Fountain) {
    v.positive("fountain.dt", f.dt);
    if f.dt > 1.0 {
        v.fail(
            "fountain.dt",
            &format!("must be at most 1 s (got {})", f.dt),
        );
    }
    v.finite("fountain.gravity", f.gravity);
    v.range_u32("fountain.batch_every", f.batch_every, 1, 1_000_000);
    v.range_u32("fountain.batch_size", f.batch_size, 0, 1_000_000);
    v.finite("fountain.floor", f.floor);
    v.positive("fountain.point_size", f.point_size as f64);
    v.colour("fountain.colour", &f.colour);
    validate_layers(v, f);
    // The flight divides by the step and needs every layer's speed and angle.
    if !v.failed() {
        validate_population(v, f);
    }
}

/// The layers, and the floor the particles thrown by them fall to.
fn validate_layers(v: &mut Validator, f: &Fountain) {
    if f.layers.is_empty() {
        v.fail("fountain.layers", "must list at least one layer");
    }
    if f.layers.len() > MAX_LAYERS {
        v.fail(
            "fountain.layers",
            &format!("lists {} layers, more than {MAX_LAYERS}", f.layers.len()),
        );
    }
    if f.floor.abs() > MAX_REACH {
        v.fail(
            "fountain.floor",
            &format!(
                "is {} m, more than {MAX_REACH} m from the nozzle: particles would be drawn where f32 cannot place them; use a floor within ±{MAX_REACH} m",
                number(f.floor)
            ),
        );
    }
    if f.layers.iter().map(|l| l.share as u64).sum::<u64>() == 0 {
        v.fail("fountain.layers", "need a total share above 0");
    }
    for (i, l) in f.layers.iter().enumerate() {
        let k = |s: &str| format!("fountain.layers[{i}].{s}");
        v.range_u32(&k("share"), l.share, 0, 1_000_000);
        v.positive(&k("speed"), l.speed);
        v.non_negative(&k("speed_variance"), l.speed_variance);
        if l.speed_variance >= l.speed {
            v.fail(
                &k("speed_variance"),
                "must be smaller than speed (a launch speed must stay positive)",
            );
        }
        v.finite(&k("elevation_deg"), l.elevation_deg);
        v.non_negative(&k("elevation_variance_deg"), l.elevation_variance_deg);
        let lo = l.elevation_deg - l.elevation_variance_deg;
        let hi = l.elevation_deg + l.elevation_variance_deg;
        if !(lo > 0.0 && hi <= 90.0) {
            v.fail(
                &k("elevation_deg"),
                &format!(
                    "± elevation_variance_deg must stay within (0, 90] degrees so particles rise (got {lo}..{hi})"
                ),
            );
        }
    }
}

/// Particles live until they fall below the floor: how long that takes bounds how many are
/// alive at once and how far they get, both checked before a run.
fn validate_population(v: &mut Validator, f: &Fountain) {
    let Some(flight) = f.launch().flight() else {
        v.fail(
            "fountain.gravity",
            &format!(
                "is {} m/s²: particles thrown up never fall back below fountain.floor = {} m, so they would pile up without end; use a gravity > 0",
                number(f.gravity),
                f.floor
            ),
        );
        return;
    };
    if flight.reach > MAX_REACH {
        v.fail(
            "fountain.layers",
            &format!(
                "throw particles {} m from the nozzle in their {:.4} s of flight, more than {MAX_REACH} m; lower the layers' speed, or raise fountain.gravity or fountain.floor",
                count(flight.reach),
                flight.lifetime
            ),
        );
        return;
    }
    let alive = f.most_alive().unwrap_or(f64::INFINITY);
    if alive > MAX_LIVE_PARTICLES {
        v.fail(
            "fountain.batch_size",
            &format!(
                "is {} every {} steps of {} s: with {:.4} s of flight until fountain.floor that is up to {} particles alive at once, more than {MAX_LIVE_PARTICLES}; lower fountain.batch_size, raise fountain.batch_every, or raise fountain.floor",
                f.batch_size,
                f.batch_every,
                f.dt,
                flight.lifetime,
                count(alive)
            ),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::validate::testing::{assert_refused, parse};

    #[test]
    fn bad_fountain_values_name_their_key() {
        assert_refused(&[
            ("[fountain]\ndt = -0.01\n", "fountain.dt"),
            ("[fountain]\ndt = nan\n", "fountain.dt"),
            (
                "[fountain]\n[[fountain.layers]]\nspeed = 1\nspeed_variance = 2\n",
                "fountain.layers[0].speed_variance",
            ),
        ]);
    }

    #[test]
    fn particles_that_pile_up_or_fly_off_are_refused() {
        assert_refused(&[
            ("[fountain]\nfloor = -1e300\n", "fountain.floor"),
            ("[fountain]\ngravity = -9.81\n", "fountain.gravity"),
            ("[fountain]\ngravity = 0\n", "fountain.gravity"),
            (
                "[fountain]\nbatch_size = 1000000\nbatch_every = 1\n",
                "fountain.batch_size",
            ),
            ("[fountain]\ngravity = 1e-6\n", "fountain.layers"),
        ]);
        let many = "[[fountain.layers]]\n".repeat(MAX_LAYERS + 1);
        assert_refused(&[(&format!("[fountain]\n{many}"), "fountain.layers")]);
        // The thesis's fountain: about 1,900 alive, bounded by 31 batches of 80.
        let f = Fountain::default();
        assert_eq!(f.most_alive(), Some(80.0 * 31.0));
    }

    #[test]
    fn defaults_fill_missing_keys() {
        let s = parse("[fountain]\n").unwrap();
        assert_eq!(s.fountain(), Some(&Fountain::default()));
    }
}

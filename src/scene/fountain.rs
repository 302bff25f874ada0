//! The `[fountain]` table: the two-layer particle fountain (thesis ch. 4).

use serde::{Deserialize, Serialize};

use super::validate::Validator;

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
    if f.layers.is_empty() {
        v.fail("fountain.layers", "must list at least one layer");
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
    fn defaults_fill_missing_keys() {
        let s = parse("[fountain]\n").unwrap();
        assert_eq!(s.fountain(), Some(&Fountain::default()));
    }
}

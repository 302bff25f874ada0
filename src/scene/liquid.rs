//! How an SPH scene is drawn: `sph.look` picks a continuous liquid body or the particles
//! themselves, and `[sph.liquid]` holds the liquid's colours and where foam shows.

use serde::{Deserialize, Serialize};

use super::validate::Validator;

/// Foam shows on surface particles faster than this fraction of the expected top speed √(2gH)
/// unless `sph.liquid.foam_speed` says otherwise. Measured on the dam break (default spacing,
/// 0.4 s in): 150 of 1600 particles, the surge's front, pass 0.8 × √(2gH).
pub const FOAM_SPEED_FRACTION: f64 = 0.8;

/// What an SPH frame shows.
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum Look {
    /// A continuous body of water from the particles' density field, foam on isolated or
    /// fast particles, solid walls.
    #[default]
    Liquid,
    /// Each particle as a sprite coloured by `sph.colour_by`, the wall particles as dim dots
    /// (for debugging the solver).
    Particles,
}

/// Colours and thresholds of `sph.look = "liquid"`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Liquid {
    /// Water colour just under the free surface, RGB 0..1.
    pub colour: [f32; 3],
    /// Colour deep below the free surface, RGB 0..1.
    pub deep_colour: [f32; 3],
    /// Absorption depth, m: this far below the free surface the tint is 63 % of the way from
    /// `colour` to `deep_colour`.
    pub depth: f64,
    /// Highlight along the free surface, RGB 0..1.
    pub rim_colour: [f32; 3],
    /// Foam and spray sprites, RGBA 0..1 (alpha: opacity of a sprite's centre).
    pub foam_colour: [f32; 4],
    /// A particle whose density is under this fraction of ρ0 has few neighbours: spray. (On
    /// the dam break a particle in the body sits at ρ0 within 0.1 %, a few in flight under 0.7;
    /// a block's corner particle is over 0.5, under 0.75.)
    pub foam_density: f64,
    /// A particle faster than this, m/s, shows foam; default 0.8 × √(2gH).
    pub foam_speed: Option<f64>,
    /// The tank walls, RGB 0..1.
    pub wall_colour: [f32; 3],
    /// Radius of each particle's footprint in the field, in spacings: larger is smoother and
    /// rounder, smaller shows single drops.
    pub radius: f64,
}

impl Default for Liquid {
    fn default() -> Self {
        Self {
            colour: [0.16, 0.52, 0.80],
            deep_colour: [0.02, 0.10, 0.30],
            depth: 0.25,
            rim_colour: [0.80, 0.93, 1.0],
            foam_colour: [0.92, 0.96, 1.0, 0.85],
            foam_density: 0.5,
            foam_speed: None,
            wall_colour: [0.42, 0.45, 0.50],
            radius: 2.0,
        }
    }
}

pub(super) fn validate_liquid(v: &mut Validator, l: &Liquid) {
    v.colour("sph.liquid.colour", &l.colour);
    v.colour("sph.liquid.deep_colour", &l.deep_colour);
    v.colour("sph.liquid.rim_colour", &l.rim_colour);
    v.colour("sph.liquid.foam_colour", &l.foam_colour);
    v.colour("sph.liquid.wall_colour", &l.wall_colour);
    v.positive("sph.liquid.depth", l.depth);
    if !(0.0..=1.0).contains(&l.foam_density) {
        v.fail(
            "sph.liquid.foam_density",
            &format!(
                "must be a fraction of sph.rest_density in 0..=1 (got {}); 0 shows no spray, 0.5 is the default",
                l.foam_density
            ),
        );
    }
    if let Some(s) = l.foam_speed {
        v.positive("sph.liquid.foam_speed", s);
    }
    // Under one spacing the footprints no longer overlap on the lattice (the body falls apart
    // into drops); past four the body swells by more than a spacing and the field costs 16×.
    if !(l.radius >= 1.0 && l.radius <= 4.0) {
        v.fail(
            "sph.liquid.radius",
            &format!(
                "must be in 1..=4 spacings (got {}); 2 is the default",
                l.radius
            ),
        );
    }
}

#[cfg(test)]
mod tests {
    use crate::scene::validate::testing::{assert_refused, parse};

    #[test]
    fn liquid_keys_are_checked() {
        let base = "[sph]\ndomain = [0, 0, 1, 1]\nblocks = [[0, 0, 0.5, 0.5]]\n";
        assert_eq!(
            parse(base).unwrap().sph().unwrap().look(),
            super::Look::Liquid
        );
        let cases = [
            (
                "[sph.liquid]\ncolour = [1.5, 0, 0]\n",
                "sph.liquid.colour[0]",
            ),
            (
                "[sph.liquid]\nfoam_colour = [1, 1, 1, -1]\n",
                "sph.liquid.foam_colour[3]",
            ),
            ("[sph.liquid]\ndepth = 0\n", "sph.liquid.depth"),
            (
                "[sph.liquid]\nfoam_density = 1.5\n",
                "sph.liquid.foam_density",
            ),
            ("[sph.liquid]\nfoam_speed = -1\n", "sph.liquid.foam_speed"),
            ("[sph.liquid]\nradius = 0.5\n", "sph.liquid.radius"),
            ("[sph.liquid]\nradius = nan\n", "sph.liquid.radius"),
        ];
        let texts: Vec<(String, &str)> = cases
            .iter()
            .map(|(extra, key)| (format!("{base}{extra}"), *key))
            .collect();
        let refs: Vec<(&str, &str)> = texts.iter().map(|(t, k)| (t.as_str(), *k)).collect();
        assert_refused(&refs);
        // An unknown look is refused by name, listing the two there are.
        let e = parse(&format!("{base}look = \"sand\"\n"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("sand") && e.contains("liquid") && e.contains("particles"),
            "{e}"
        );
        parse(&format!(
            "{base}look = \"particles\"\n[sph.liquid]\nradius = 4\n"
        ))
        .unwrap();
    }
}

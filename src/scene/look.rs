//! The `[sky]` and `[pool]` tables: what surrounds the water of the surface scenes and the
//! fountain's basin. Only looks: nothing here changes the simulation.

use serde::{Deserialize, Serialize};

use super::validate::{Validator, number};

/// Largest pool depth, rim, deck width or basin side, m: far beyond any scene (the built-in
/// pools are under 5 m), and small enough that f32 places every vertex to a fraction of a mm.
pub const MAX_POOL_SIZE: f64 = 1000.0;

/// The environment: the sky drawn behind everything and reflected by the water.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Sky {
    /// Draw the sky (and the pool) at all; `false` keeps the plain `output.background` and
    /// water that reflects `horizon` alone, as before surroundings existed.
    pub show: bool,
    /// Colour straight up, RGB 0..1.
    pub zenith: [f32; 3],
    /// Colour at the horizon, RGB 0..1.
    pub horizon: [f32; 3],
    /// Colour below the horizon (the far ground), RGB 0..1.
    pub ground: [f32; 3],
    /// Direction towards the sun, the light of the water's highlight and of the pool (need not
    /// be unit length; its y must be > 0: a sun below the horizon lights nothing).
    pub sun: [f32; 3],
}

impl Default for Sky {
    fn default() -> Self {
        Self {
            show: true,
            zenith: [0.22, 0.42, 0.72],
            horizon: [0.72, 0.82, 0.92],
            ground: [0.42, 0.43, 0.38],
            sun: [0.0, 0.5, -1.0],
        }
    }
}

/// A tiled pool around the water: its bottom and walls seen through the surface, its rim and a
/// deck around it seen beside it. For a surface scene it fits the grid; for the fountain it is
/// the basin whose water level is `fountain.floor`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Pool {
    /// Draw the pool; `false` leaves the water floating in front of the sky.
    pub show: bool,
    /// Depth of the bottom below the water's rest level, m.
    pub depth: f64,
    /// Height of the walls' top above the water's rest level, m.
    pub rim: f64,
    /// Width of the deck around the pool, m.
    pub deck: f64,
    /// Side of a tile on the bottom and the walls, m.
    pub tile: f64,
    /// The fountain's basin, [x, z] side lengths, m, centred under the nozzle; by default it
    /// holds every particle's landing point. Surface scenes take the grid's size and refuse it.
    pub size: Option<[f64; 2]>,
    /// Tile colour, RGB 0..1.
    pub colour: [f32; 3],
    /// Colour of the lines between tiles, RGB 0..1.
    pub grout: [f32; 3],
    /// Deck colour, RGB 0..1.
    pub deck_colour: [f32; 3],
    /// Distance over which light in the water keeps 1/e of itself, m: smaller is murkier, the
    /// deep parts tinted towards `surface.colour`.
    pub clarity: f64,
}

impl Default for Pool {
    fn default() -> Self {
        Self {
            show: true,
            depth: 0.3,
            rim: 0.05,
            deck: 0.6,
            tile: 0.16,
            size: None,
            colour: [0.45, 0.72, 0.80],
            grout: [0.88, 0.92, 0.92],
            deck_colour: [0.66, 0.62, 0.55],
            clarity: 0.6,
        }
    }
}

pub(super) fn validate_sky(v: &mut Validator, s: &Sky) {
    v.colour("sky.zenith", &s.zenith);
    v.colour("sky.horizon", &s.horizon);
    v.colour("sky.ground", &s.ground);
    for (i, x) in s.sun.iter().enumerate() {
        v.finite(&format!("sky.sun[{i}]"), *x as f64);
    }
    let sun = glam::Vec3::from(s.sun);
    if !(sun.is_finite() && sun.length() > 1e-6 && sun.normalize().y > 1e-3) {
        v.fail(
            "sky.sun",
            &format!(
                "is {:?}: the direction towards the sun needs an upward part (y > 0), or nothing is lit; e.g. [0, 0.5, -1]",
                s.sun
            ),
        );
    }
}

/// `surface` tells a surface scene (the pool fits the grid) from the fountain (a basin).
pub(super) fn validate_pool(v: &mut Validator, p: &Pool, surface: bool) {
    let sizes = [
        ("pool.depth", p.depth),
        ("pool.tile", p.tile),
        ("pool.clarity", p.clarity),
    ];
    for (key, x) in sizes {
        v.positive(key, x);
    }
    v.non_negative("pool.rim", p.rim);
    v.non_negative("pool.deck", p.deck);
    let mut all = vec![
        ("pool.depth", p.depth),
        ("pool.rim", p.rim),
        ("pool.deck", p.deck),
        ("pool.tile", p.tile),
        ("pool.clarity", p.clarity),
    ];
    match p.size {
        Some(_) if surface => v.fail(
            "pool.size",
            "is for the fountain's basin: a surface scene's pool is the grid (surface.cols × surface.cell_size by surface.rows × surface.cell_size); remove pool.size",
        ),
        Some([x, z]) => {
            v.positive("pool.size[0]", x);
            v.positive("pool.size[1]", z);
            all.extend([("pool.size[0]", x), ("pool.size[1]", z)]);
        }
        None => {}
    }
    for (key, x) in all {
        if x > MAX_POOL_SIZE {
            v.fail(
                key,
                &format!(
                    "is {} m, more than {MAX_POOL_SIZE} m; use a value up to {MAX_POOL_SIZE}",
                    number(x)
                ),
            );
        }
    }
    v.colour("pool.colour", &p.colour);
    v.colour("pool.grout", &p.grout);
    v.colour("pool.deck_colour", &p.deck_colour);
}

#[cfg(test)]
mod tests {
    use crate::scene::validate::testing::assert_refused;

    #[test]
    fn bad_surroundings_are_refused_naming_the_key() {
        let surface = "[surface]\n";
        let fountain = "[fountain]\n";
        let cases = [
            (format!("{surface}[sky]\nsun = [0, -1, 0]\n"), "sky.sun"),
            (format!("{surface}[sky]\nsun = [0, 0, 0]\n"), "sky.sun"),
            (
                format!("{surface}[sky]\nzenith = [2, 0, 0]\n"),
                "sky.zenith[0]",
            ),
            (format!("{surface}[pool]\ndepth = 0\n"), "pool.depth"),
            (format!("{surface}[pool]\ndeck = -1\n"), "pool.deck"),
            (format!("{surface}[pool]\nrim = 1e9\n"), "pool.rim"),
            (format!("{surface}[pool]\nsize = [1, 1]\n"), "pool.size"),
            (format!("{fountain}[pool]\nsize = [0, 1]\n"), "pool.size[0]"),
            (format!("{fountain}[pool]\ntile = inf\n"), "pool.tile"),
            (
                format!("{fountain}[pool]\ngrout = [0, 0, -1]\n"),
                "pool.grout[2]",
            ),
            ("[sph]\n[pool]\n".to_string(), "pool"),
            ("[sph]\n[sky]\n".to_string(), "sky"),
        ];
        let cases: Vec<(&str, &str)> = cases.iter().map(|(t, k)| (t.as_str(), *k)).collect();
        assert_refused(&cases);
    }
}

//! The initial surface: its shapes, their defaults, and how far a bump reaches.

use serde::{Deserialize, Serialize};

/// Most cells the initial bumps may visit in all (a drop visits the cells within its reach):
/// about two seconds of set-up.
pub const MAX_SETUP_CELLS: f64 = (1u64 << 28) as f64;

/// How far from its centre a Gaussian bump `amplitude·exp(−r²/(2·width²))` still changes an f32
/// height, m. Beyond it the term is under 2⁻¹⁶⁰ (far below f32's smallest step, 2⁻¹⁴⁹) and
/// rounds to zero, so the set-up skips those cells and the heights stay the same, bit for bit.
pub fn bump_reach(amplitude: f64, width: f64) -> f64 {
    let orders = amplitude.abs().ln() + 160.0 * std::f64::consts::LN_2;
    width * (2.0 * orders.max(0.0)).sqrt()
}

/// Cells along one side of the grid (`n` of them) that a bump of `reach` visits: its reach on
/// both sides, and two cells of margin each way (`HeightField::near`).
pub fn bump_span(reach: f64, cell: f64, n: u32) -> f64 {
    (2.0 * reach / cell + 4.0).min(n as f64)
}

/// The initial surface, chosen by `shape` (the thesis chose them with keys 1..n). Every key
/// but `shape` is optional: the defaults are the built-in scenes' values where one uses the
/// shape (`surface-drop`'s bump, `surface-standing`'s mode), so `shape = "bump"` alone shows
/// something.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(tag = "shape", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Initial {
    /// Calm water. (A struct variant, so serde refuses keys given with it.)
    Flat {},
    /// One Gaussian bump `amplitude·exp(−r²/(2·width²))`.
    Bump {
        /// Height of the bump, m.
        #[serde(default = "bump_amplitude")]
        amplitude: f64,
        /// Centre [x, z], m.
        #[serde(default)]
        centre: [f64; 2],
        /// Standard deviation, m.
        #[serde(default = "bump_width")]
        width: f64,
    },
    /// `count` Gaussian bumps at random places.
    Drops {
        #[serde(default = "drops_count")]
        count: u32,
        /// Height of each, m.
        #[serde(default = "drops_amplitude")]
        amplitude: f64,
        /// Standard deviation, m.
        #[serde(default = "drops_width")]
        width: f64,
        #[serde(default = "default_seed")]
        seed: u64,
    },
    /// The standing eigenmode `amplitude·cos(π m (j+½)/cols)·cos(π n (i+½)/rows)`.
    Standing {
        #[serde(default = "standing_amplitude")]
        amplitude: f64,
        #[serde(default = "standing_m")]
        m: u32,
        #[serde(default = "standing_n")]
        n: u32,
    },
    /// A travelling plane wave `amplitude·cos(k·x)` moving along `direction_deg`.
    Plane {
        #[serde(default = "plane_amplitude")]
        amplitude: f64,
        /// Wavelength, m (at least two cells).
        #[serde(default = "plane_wavelength")]
        wavelength: f64,
        /// Direction of travel in the x–z plane, degrees from +x towards +z.
        #[serde(default)]
        direction_deg: f64,
    },
}

impl Initial {
    /// The keys each shape takes besides `shape`, by shape name. `--set
    /// surface.initial.shape=…` drops the file's keys the new shape does not take
    /// (`Scene::read`); a test checks this list against the enum.
    pub(in crate::scene) const KEYS: &[(&str, &[&str])] = &[
        ("flat", &[]),
        ("bump", &["amplitude", "centre", "width"]),
        ("drops", &["count", "amplitude", "width", "seed"]),
        ("standing", &["amplitude", "m", "n"]),
        ("plane", &["amplitude", "wavelength", "direction_deg"]),
    ];

    /// After `--set surface.initial.shape=…` on `doc`: keep only the keys the new shape takes,
    /// so switching the shape of a file's `[surface.initial]` does not fail on the old shape's
    /// keys. An unknown shape is left for the parser to refuse by name.
    pub(in crate::scene) fn keep_keys_of_shape(doc: &mut toml::Table) {
        let Some(toml::Value::Table(initial)) = doc
            .get_mut("surface")
            .and_then(|s| s.as_table_mut())
            .and_then(|s| s.get_mut("initial"))
        else {
            return;
        };
        let shape = initial.get("shape").and_then(|s| s.as_str()).unwrap_or("");
        let Some((_, keys)) = Initial::KEYS.iter().find(|(name, _)| *name == shape) else {
            return;
        };
        initial.retain(|k, _| k == "shape" || keys.contains(&k));
    }
}

impl Default for Initial {
    fn default() -> Self {
        Initial::Flat {}
    }
}

// The defaults of `Initial`'s keys (serde takes functions), documented in scenes/README.md.
fn bump_amplitude() -> f64 {
    0.05
}

fn bump_width() -> f64 {
    0.04
}

fn drops_count() -> u32 {
    10
}

fn drops_amplitude() -> f64 {
    0.02
}

fn drops_width() -> f64 {
    0.03
}

fn standing_amplitude() -> f64 {
    0.04
}

fn standing_m() -> u32 {
    3
}

fn standing_n() -> u32 {
    2
}

fn plane_amplitude() -> f64 {
    0.02
}

fn plane_wavelength() -> f64 {
    0.25
}

fn default_seed() -> u64 {
    1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bump_reaches_as_far_as_it_changes_an_f32() {
        let (a, w) = (0.05, 0.04);
        let r = bump_reach(a, w);
        let at = |x: f64| (a * (-x * x / (2.0 * w * w)).exp()) as f32;
        assert_eq!(at(r), 0.0);
        assert!(at(0.8 * r) > 0.0, "not far beyond: {r}");
        assert_eq!(bump_reach(0.0, w), 0.0);
    }
}

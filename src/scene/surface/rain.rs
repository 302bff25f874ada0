//! The `[rain]` table: drops falling onto the surface, their defaults, their flight, and the
//! checks that bound their number, their reach and their splashes.

use serde::{Deserialize, Serialize};

use super::validate::largest_radius;
use super::{MAX_BRUSH_CELLS, Surface, brush_cells};
use crate::scene::flight::{Launch, MAX_LIVE_PARTICLES, MAX_REACH};
use crate::scene::validate::{Validator, count, number};

/// Rain: particles (the fountain's particle system) falling onto the surface.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Rain {
    pub seed: u64,
    /// Drops born per second.
    pub rate: f64,
    /// Where drops are born, [x_min, z_min, x_max, z_max] in m; default: over the whole grid.
    pub area: Option<[f64; 4]>,
    /// Birth height above the rest level, m.
    pub height: f64,
    /// Initial velocity [vx, vy, vz], m/s.
    pub velocity: [f64; 3],
    /// Each velocity component varies uniformly by ± this, m/s.
    pub speed_variance: f64,
    /// Gravitational acceleration along −y, m/s².
    pub gravity: f64,
    /// Drop diameter, m.
    pub size: f32,
    /// Coupling: 1 shares a drop's momentum with a water column of one cell times one brush
    /// radius (the brush's peak impulse is `impact · |v_y| · V_drop / (h² · radius)`).
    pub impact: f64,
    /// Brush radius of a drop's splash, m.
    pub radius: f64,
    /// Drop colour, RGBA 0..1.
    pub colour: [f32; 4],
}

impl Rain {
    /// Where drops are born over `surface`: `area`, or the whole grid.
    pub fn area_over(&self, surface: &Surface) -> [f64; 4] {
        self.area.unwrap_or(surface.corners())
    }

    /// Drops that miss the grid fall on until well below any wave, then die.
    pub fn floor(&self) -> f64 {
        -1.0 - self.height.abs()
    }

    /// How drops are thrown over `surface`.
    pub fn launch(&self, surface: &Surface) -> Launch {
        let a = self.area_over(surface);
        let [vx, vy, vz] = self.velocity;
        let var = self.speed_variance;
        Launch {
            y0: self.height,
            spread: a.iter().fold(0.0, |m, x| m.max(x.abs())),
            vy: [vy - var, vy + var],
            vh: vx.abs().max(vz.abs()) + var,
            gravity: self.gravity,
            floor: self.floor(),
            dt: surface.dt,
        }
    }

    /// Most drops in the air at once (the ones that hit the water die sooner): `None` if they
    /// never fall below the floor.
    pub fn most_alive(&self, surface: &Surface) -> Option<f64> {
        let per_step = (self.rate * surface.dt).floor() + 1.0;
        self.launch(surface).most_alive(per_step, 1.0)
    }
}

impl Default for Rain {
    fn default() -> Self {
        Self {
            seed: 1,
            rate: 40.0,
            area: None,
            height: 1.0,
            velocity: [0.0, -2.0, 0.0],
            speed_variance: 0.2,
            gravity: 9.81,
            size: 0.012,
            impact: 1.0,
            radius: 0.02,
            colour: [0.75, 0.85, 1.0, 0.8],
        }
    }
}

pub(in crate::scene) fn validate_rain(v: &mut Validator, r: &Rain, s: &Surface) {
    v.non_negative("rain.rate", r.rate);
    if r.rate * s.dt > 100_000.0 {
        v.fail(
            "rain.rate",
            &format!("gives {} drops per step; at most 100000", r.rate * s.dt),
        );
    }
    if let Some(a) = r.area {
        v.finite_all("rain.area", &a);
        if !(a[2] > a[0] && a[3] > a[1]) {
            v.fail(
                "rain.area",
                "must be [x_min, z_min, x_max, z_max] with max > min",
            );
        }
    }
    v.finite("rain.height", r.height);
    v.finite_all("rain.velocity", &r.velocity);
    v.non_negative("rain.speed_variance", r.speed_variance);
    v.finite("rain.gravity", r.gravity);
    v.positive("rain.size", r.size as f64);
    v.non_negative("rain.impact", r.impact);
    v.positive("rain.radius", r.radius);
    v.colour("rain.colour", &r.colour);
    if !v.failed() {
        validate_rain_flight(v, r, s);
    }
    if !v.failed() {
        validate_splashes(v, r, s);
    }
}

/// Drops land about as fast as they are born: their splashes, a brush each, within
/// `MAX_BRUSH_CELLS` a step.
fn validate_splashes(v: &mut Validator, r: &Rain, s: &Surface) {
    if r.rate == 0.0 {
        return;
    }
    let per_step = (r.rate * s.dt).floor() + 1.0;
    let brush = brush_cells(r.radius, s);
    let cells = per_step * brush;
    if brush > MAX_BRUSH_CELLS {
        v.fail(
            "rain.radius",
            &format!(
                "is {} m: one splash touches {} cells, more than {MAX_BRUSH_CELLS} a step; use a rain.radius of at most {} m",
                number(r.radius),
                count(brush),
                number(largest_radius(s))
            ),
        );
    } else if cells > MAX_BRUSH_CELLS {
        v.fail(
            "rain.rate",
            &format!(
                "is {} drops/s: up to {} drops land a step (rain.rate · dt + 1), each splashing {} cells (rain.radius = {} m), {} cells a step, more than {MAX_BRUSH_CELLS}; lower rain.rate or rain.radius",
                number(r.rate),
                count(per_step),
                count(brush),
                number(r.radius),
                count(cells)
            ),
        );
    }
}

/// Drops live until they hit the water or fall below the floor: bound how far they get and how
/// many are in the air at once, as the fountain's particles are.
fn validate_rain_flight(v: &mut Validator, r: &Rain, s: &Surface) {
    if r.height.abs() > MAX_REACH {
        v.fail(
            "rain.height",
            &format!(
                "is {} m; it must be within ±{MAX_REACH} m",
                number(r.height)
            ),
        );
    }
    if r.area_over(s).iter().any(|x| x.abs() > MAX_REACH) {
        v.fail(
            "rain.area",
            &format!("must lie within ±{MAX_REACH} m of the origin"),
        );
    }
    if r.rate == 0.0 || v.failed() {
        return;
    }
    let Some(flight) = r.launch(s).flight() else {
        v.fail(
            "rain.gravity",
            &format!(
                "is {} m/s² with rain.velocity {:?}: drops would never fall to the water, and pile up without end; use a gravity > 0",
                number(r.gravity),
                r.velocity
            ),
        );
        return;
    };
    if flight.reach > MAX_REACH {
        v.fail(
            "rain.velocity",
            &format!(
                "is {:?} m/s: under rain.gravity = {} m/s² drops would fly {} m from the origin in their {:.4} s of flight, more than {MAX_REACH} m; throw them slower or downwards",
                r.velocity,
                r.gravity,
                count(flight.reach),
                flight.lifetime
            ),
        );
        return;
    }
    let alive = r.most_alive(s).unwrap_or(f64::INFINITY);
    if alive > MAX_LIVE_PARTICLES {
        v.fail(
            "rain.rate",
            &format!(
                "is {} drops/s: with up to {:.4} s of flight that is up to {} drops in the air at once, more than {MAX_LIVE_PARTICLES}; lower rain.rate or rain.height",
                r.rate,
                flight.lifetime,
                count(alive)
            ),
        );
    }
}

#[cfg(test)]
mod tests {
    use crate::scene::validate::testing::{assert_refused, parse};

    #[test]
    fn rain_that_never_lands_or_flies_off_is_refused() {
        assert_refused(&[
            ("[surface]\n[rain]\ngravity = -9.81\n", "rain.gravity"),
            (
                "[surface]\n[rain]\ngravity = 0\nvelocity = [0, 1, 0]\n",
                "rain.gravity",
            ),
            (
                "[surface]\n[rain]\nvelocity = [0, 1e6, 0]\n",
                "rain.velocity",
            ),
            ("[surface]\n[rain]\nheight = 1e300\n", "rain.height"),
            ("[surface]\n[rain]\narea = [-1e300, 0, 1, 1]\n", "rain.area"),
            (
                "[surface]\n[rain]\nrate = 10000000\nvelocity = [0, 20, 0]\n",
                "rain.rate",
            ),
        ]);
        // No rain at all may have any gravity; falling at a constant speed lands.
        parse("[surface]\n[rain]\nrate = 0\ngravity = -1\n").unwrap();
        parse("[surface]\n[rain]\ngravity = 0\nvelocity = [0, -2, 0]\n").unwrap();
    }
}

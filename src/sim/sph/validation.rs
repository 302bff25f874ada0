//! Experimental reference data and the measurement that compares the solver with it, shared by
//! the tests and `cargo bench --bench sph -- accuracy`.

use super::solver::Solver;
use crate::scene::{self, Scene};
use crate::sim::SimError;

/// Martin & Moyce (1952), collapse of a square column: front position Z = x/a against
/// T = t·√(g/a), as digitised in later papers (`../shared/reference/sph.md`).
pub const MARTIN_MOYCE: [(f64, f64); 18] = [
    (0.43, 1.11),
    (0.62, 1.22),
    (0.80, 1.44),
    (0.97, 1.67),
    (1.14, 1.89),
    (1.29, 2.11),
    (1.45, 2.33),
    (1.62, 2.56),
    (1.76, 2.78),
    (1.93, 3.00),
    (2.07, 3.22),
    (2.24, 3.44),
    (2.40, 3.67),
    (2.54, 3.89),
    (2.71, 4.11),
    (2.87, 4.33),
    (3.04, 4.56),
    (3.21, 4.78),
];

/// How the built-in dam break compares with the experiment over T ∈ [1, 3].
#[derive(Debug, Clone, Copy)]
pub struct DamBreakError {
    pub particles: usize,
    /// Largest |Z_sim/Z_exp − 1|.
    pub worst: f64,
    /// Mean |Z_sim/Z_exp − 1|.
    pub mean: f64,
}

/// Run the built-in `sph-dam-break` at `spacing` (the front is the rightmost particle).
pub fn dam_break_error(spacing: f64) -> DamBreakError {
    let mut c = Scene::load("sph-dam-break")
        .expect("the built-in scene is valid")
        .sph
        .expect("it is an SPH scene");
    c.spacing = spacing;
    let (particles, front) = dam_break_front(&c).expect("the built-in dam break is stable");
    let (worst, mean) = front_error(&front, |k| MARTIN_MOYCE[k].1);
    DamBreakError {
        particles,
        worst,
        mean,
    }
}

/// The front Z = x/a of a dam break set up by `c` at each of Martin & Moyce's times T, and the
/// particle count. The column is `c.blocks[0]`, against the left wall.
pub fn dam_break_front(c: &scene::Sph) -> Result<(usize, Vec<(f64, f64)>), SimError> {
    let a = c.blocks[0][2] - c.blocks[0][0];
    let mut s = Solver::new(c);
    let mut front = Vec::new();
    for (t_star, _) in MARTIN_MOYCE {
        s.advance_to(
            t_star * (a / c.gravity).sqrt(),
            c.max_substeps.saturating_mul(1000),
        )?;
        s.check()?;
        let x = s.pos.iter().map(|p| p.x).fold(0.0, f64::max) - c.domain[0];
        front.push((t_star, x / a));
    }
    Ok((s.len(), front))
}

/// Worst and mean |Z/Z_ref − 1| over T ∈ [1, 3], with `reference(k)` the reference Z at the
/// k-th of Martin & Moyce's times.
pub fn front_error(front: &[(f64, f64)], reference: impl Fn(usize) -> f64) -> (f64, f64) {
    let (mut worst, mut sum, mut n) = (0.0f64, 0.0, 0);
    for (k, &(t_star, z)) in front.iter().enumerate() {
        if (1.0..=3.0).contains(&t_star) {
            let e = (z / reference(k) - 1.0).abs();
            worst = worst.max(e);
            sum += e;
            n += 1;
        }
    }
    (worst, sum / n.max(1) as f64)
}

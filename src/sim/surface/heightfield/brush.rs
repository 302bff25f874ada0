//! The brush that strokes and splashes stir the field with: a volume-conserving velocity
//! impulse over the cells round a point.

use super::HeightField;

impl HeightField {
    /// Disturb the surface around a cell with a smooth, volume-conserving brush: a velocity
    /// impulse shaped as a Gaussian dip of σ = radius/3 minus a Gaussian of 2σ, scaled so the
    /// weights sum to exactly zero over the cells it covers (also where the grid edge clips it),
    /// with peak `strength` (m/s, positive pushes water down). σ is at least one cell, so a
    /// brush never makes a single-cell spike. Returns the cells touched.
    pub fn apply_brush(&mut self, row: f64, col: f64, strength: f64, radius: f64) -> u64 {
        let sigma = (radius / 3.0 / self.h).max(1.0);
        // Validation bounds the window by this same reach (`scene::brush_cells`).
        let reach = crate::scene::brush_reach(radius, self.h) as i64;
        let (r0, c0) = (row.round() as i64, col.round() as i64);
        // Saturating: a radius of 1e300 m has a reach of i64::MAX cells (clipped to the grid).
        let rows =
            r0.saturating_sub(reach).max(0)..=r0.saturating_add(reach).min(self.rows as i64 - 1);
        let cols =
            c0.saturating_sub(reach).max(0)..=c0.saturating_add(reach).min(self.cols as i64 - 1);
        if rows.is_empty() || cols.is_empty() {
            return 0;
        }
        let g = |s: f64, r2: f64| (-r2 / (2.0 * s * s)).exp();
        let (mut s1, mut s2) = (0.0, 0.0);
        for r in rows.clone() {
            for c in cols.clone() {
                let r2 = (r as f64 - row).powi(2) + (c as f64 - col).powi(2);
                s1 += g(sigma, r2);
                s2 += g(2.0 * sigma, r2);
            }
        }
        let ratio = s1 / s2;
        // Peak weight (at the brush centre): 1 − ratio (about 3/4 away from edges).
        let scale = strength / (1.0 - ratio).max(1e-12);
        let mut touched = 0;
        for r in rows {
            for c in cols.clone() {
                let r2 = (r as f64 - row).powi(2) + (c as f64 - col).powi(2);
                let w = g(sigma, r2) - ratio * g(2.0 * sigma, r2);
                let i = r as usize * self.cols + c as usize;
                self.v[i] -= (scale * w) as f32;
                touched += 1;
            }
        }
        touched
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::{H, field};

    #[test]
    fn the_brush_conserves_volume_and_spreads_over_cells() {
        let mut f = field(40, 40, 0.5, 1.0);
        // Centre, edge and corner: clipped footprints are renormalised to zero sum too.
        for (r, c) in [(20.0, 20.0), (0.0, 17.3), (39.0, 39.0)] {
            f.apply_brush(r, c, 0.1, 4.0 * H);
        }
        let v = f.velocities();
        let sum: f64 = v.iter().map(|&x| x as f64).sum();
        let abs: f64 = v.iter().map(|&x| x.abs() as f64).sum();
        assert!(sum.abs() < 1e-6 * abs, "Σv = {sum}, Σ|v| = {abs}");
        // Peak is the requested strength, and it is no single-cell spike.
        let centre = v[20 * 40 + 20];
        assert!((centre + 0.1).abs() < 1e-6, "{centre}");
        let neighbour = v[20 * 40 + 21];
        assert!(
            neighbour < 0.0 && neighbour.abs() > 0.5 * centre.abs(),
            "{neighbour}"
        );
        for _ in 0..500 {
            f.step();
        }
        assert!(
            f.volume().abs() < 1e-6 * abs * H * H * 100.0,
            "volume {}",
            f.volume()
        );
    }
}

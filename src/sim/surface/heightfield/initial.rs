//! The field's initial surface: bumps, random drops, a standing mode or a plane wave set up
//! from the scene's `[surface.initial]`.

use super::HeightField;
use crate::scene::{self, Initial};
use crate::sim::rng::SimRng;

impl HeightField {
    /// Heights and velocities at t = 0 for `init`.
    pub fn set_initial(&mut self, init: &Initial) {
        let (cols, rows) = (self.cols, self.rows);
        let mut u = vec![0.0f32; cols * rows];
        let mut v = vec![0.0f32; cols * rows];
        match *init {
            Initial::Flat {} => {}
            Initial::Bump {
                amplitude,
                centre,
                width,
            } => self.add_bump(&mut u, centre, amplitude, width),
            Initial::Drops {
                count,
                amplitude,
                width,
                seed,
            } => {
                let mut rng = SimRng::new(seed);
                let [ex, ez] = [cols as f64 * self.h, rows as f64 * self.h];
                for _ in 0..count {
                    let x = self.origin[0] + ex * rng.unit();
                    let z = self.origin[1] + ez * rng.unit();
                    self.add_bump(&mut u, [x, z], amplitude, width);
                }
            }
            Initial::Standing { amplitude, m, n } => {
                for row in 0..rows {
                    for col in 0..cols {
                        u[row * cols + col] =
                            (amplitude * standing_mode(m, cols, col) * standing_mode(n, rows, row))
                                as f32;
                    }
                }
            }
            Initial::Plane {
                amplitude,
                wavelength,
                direction_deg,
            } => {
                let k = std::f64::consts::TAU / wavelength;
                let (sz, cx) = direction_deg.to_radians().sin_cos();
                let (kx, kz) = (k * cx, k * sz);
                let omega = discrete_omega(kx, kz, self.c, self.h, self.dt);
                for row in 0..rows {
                    for col in 0..cols {
                        let [x, z] = self.cell_centre(row, col);
                        let phase = kx * x + kz * z;
                        let i = row * cols + col;
                        // u = A·cos(k·x − ωt): heights now, and the leapfrog velocity of the
                        // half step before, (u(0) − u(−dt))/dt, so the wave starts travelling.
                        u[i] = (amplitude * phase.cos()) as f32;
                        v[i] = (amplitude * (phase.cos() - (phase + omega * self.dt).cos())
                            / self.dt) as f32;
                    }
                }
            }
        }
        self.set_state(&u, Some(&v));
    }

    /// Add `amplitude·exp(−r²/(2·width²))` around `centre` to the heights `u`, in the cells
    /// within its reach only: the others it would add exactly zero to (`scene::bump_reach`), and
    /// skipping them makes 10,000 drops on an 8192² grid seconds of work rather than an hour.
    fn add_bump(&self, u: &mut [f32], centre: [f64; 2], amplitude: f64, width: f64) {
        let reach = scene::bump_reach(amplitude, width);
        let near_rows = self.near(centre[1], reach, self.origin[1], self.rows);
        let near_cols = self.near(centre[0], reach, self.origin[0], self.cols);
        for row in near_rows {
            for col in near_cols.clone() {
                let [x, z] = self.cell_centre(row, col);
                let r2 = (x - centre[0]).powi(2) + (z - centre[1]).powi(2);
                u[row * self.cols + col] +=
                    (amplitude * (-r2 / (2.0 * width * width)).exp()) as f32;
            }
        }
    }

    /// The cells along one axis (`n` of them from `origin`) whose centres lie within `reach`
    /// of `x`, and one more each way so that rounding cannot leave one out.
    fn near(&self, x: f64, reach: f64, origin: f64, n: usize) -> std::ops::Range<usize> {
        let lo = ((x - reach - origin) / self.h - 1.0).floor().max(0.0) as usize;
        let hi = ((x + reach - origin) / self.h + 1.0).ceil().min(n as f64) as usize;
        lo..hi.max(lo)
    }
}

/// The clamped-edge eigenvector `cos(π m (j + ½)/n)`.
pub fn standing_mode(m: u32, n: usize, j: usize) -> f64 {
    (std::f64::consts::PI * m as f64 * (j as f64 + 0.5) / n as f64).cos()
}

/// Angular frequency of wave number (kx, kz) on the grid, from the leapfrog dispersion relation
/// `sin²(ω·dt/2) = r²·[sin²(kx·h/2) + sin²(kz·h/2)]`.
pub fn discrete_omega(kx: f64, kz: f64, c: f64, h: f64, dt: f64) -> f64 {
    let r = c * dt / h;
    let s = r * ((kx * h / 2.0).sin().powi(2) + (kz * h / 2.0).sin().powi(2)).sqrt();
    2.0 * s.min(1.0).asin() / dt
}

#[cfg(test)]
mod tests {
    use super::super::testing::{H, field};
    use super::*;

    /// Summed only near each bump, the initial heights are those of summing every bump into
    /// every cell, bit for bit: drops of every size, off the grid, negative, at the extremes.
    #[test]
    fn bumps_summed_near_their_centres_are_the_whole_sum() {
        let (cols, rows) = (70, 50);
        for (count, amplitude, width, seed) in [
            (40, 0.02, 0.03, 3),
            (7, -0.5, 0.004, 9),
            (5, 1e300, 0.05, 1),
            (5, 1e-300, 0.2, 2),
            (3, 0.1, 5.0, 4),
        ] {
            let mut f = field(cols, rows, 0.5, 1.0);
            f.set_initial(&Initial::Drops {
                count,
                amplitude,
                width,
                seed,
            });
            let mut rng = SimRng::new(seed);
            let [ex, ez] = [cols as f64 * H, rows as f64 * H];
            let mut u = vec![0.0f32; cols * rows];
            for _ in 0..count {
                let x = f.origin[0] + ex * rng.unit();
                let z = f.origin[1] + ez * rng.unit();
                for row in 0..rows {
                    for col in 0..cols {
                        let [cx, cz] = f.cell_centre(row, col);
                        let r2 = (cx - x).powi(2) + (cz - z).powi(2);
                        u[row * cols + col] +=
                            (amplitude * (-r2 / (2.0 * width * width)).exp()) as f32;
                    }
                }
            }
            let same = f
                .heights()
                .iter()
                .zip(&u)
                .all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same, "{count} drops of {amplitude} × {width}");
        }
        // A bump centred off the grid adds nothing, as in the whole sum.
        let mut f = field(cols, rows, 0.5, 1.0);
        f.set_initial(&Initial::Bump {
            amplitude: 0.1,
            centre: [1e6, -1e6],
            width: 0.01,
        });
        assert!(f.heights().iter().all(|&u| u.to_bits() == 0));
    }
}

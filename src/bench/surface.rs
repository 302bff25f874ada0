//! Height-field water: the period of a standing wave against the continuum wave equation's
//! `T = 2π/(c·k)`, across grid resolutions (one curve per Courant number). The grid's own
//! dispersion makes short waves slow; finer grids and Courant numbers near the limit shrink it.

use std::f64::consts::{PI, TAU};
use std::time::Instant;

use super::{Sample, Study};
use crate::scene::Initial;
use crate::sim::surface::{HeightField, standing_mode};

/// The studies' names: their tables, and their files in `bench --out`.
pub const NAME: &str = "surface";
pub const RING: &str = "surface-ring";

/// The basin, m, and the wave speed, m/s (the built-in wave scenes' speed).
const LX: f64 = 1.0;
const LZ: f64 = 0.75;
const C: f64 = 0.5;
/// The (3, 2) mode, as in `surface-standing`.
const M: u32 = 3;
const N: u32 = 2;
/// Periods simulated.
const PERIODS: f64 = 6.0;

/// Seconds spent stepping, and the measured period's relative error.
fn standing(cols: usize, courant: f64) -> (f64, f64) {
    let rows = cols * 3 / 4;
    let h = LX / cols as f64;
    let dt = courant * h / C;
    let mut f = HeightField::with_parameters(cols, rows, h, C, dt, 1.0);
    let phi: Vec<f32> = (0..rows * cols)
        .map(|k| (standing_mode(M, cols, k % cols) * standing_mode(N, rows, k / cols)) as f32)
        .collect();
    f.set_state(&phi, None);
    let pp: f64 = phi.iter().map(|&p| (p as f64).powi(2)).sum();
    let amplitude = |u: &[f32]| {
        u.iter()
            .zip(&phi)
            .map(|(&u, &p)| u as f64 * p as f64)
            .sum::<f64>()
            / pp
    };
    let k = PI * ((M as f64 / LX).powi(2) + (N as f64 / LZ).powi(2)).sqrt();
    let period = TAU / (C * k);
    let steps = (PERIODS * period / dt).ceil() as usize;
    let (mut prev, mut crossings, mut stepping) = (1.0f64, Vec::new(), 0.0);
    for step in 1..=steps {
        let t0 = Instant::now();
        f.step();
        stepping += t0.elapsed().as_secs_f64();
        let a = amplitude(f.heights());
        if prev.signum() != a.signum() {
            // A sinusoid is straight at its zero crossings.
            crossings.push((step as f64 - 1.0 + prev / (prev - a)) * dt);
        }
        prev = a;
    }
    let half = crossings.len() - 1;
    let measured = 2.0 * (crossings[half] - crossings[0]) / half as f64;
    (stepping, (measured / period - 1.0).abs())
}

pub fn study(quick: bool) -> Study {
    let sizes: &[usize] = if quick {
        &[16, 32, 64]
    } else {
        &[16, 32, 64, 128, 256]
    };
    let mut samples = Vec::new();
    for courant in [0.25, 0.5, 0.7] {
        for &cols in sizes {
            // Short runs again, keeping the fastest (a shared machine only slows runs down).
            let (mut wall, error) = standing(cols, courant);
            let mut total = wall;
            while total < 0.3 && wall < 0.1 {
                let (w, _) = standing(cols, courant);
                wall = wall.min(w);
                total += w;
            }
            samples.push(Sample::new(
                &format!("Courant r = {courant}"),
                format!("{cols}×{} cells", cols * 3 / 4),
                wall,
                error,
            ));
        }
    }
    let largest = *sizes.last().expect("at least one size");
    let setting = format!("{largest}×{} cells", largest * 3 / 4);
    let at = |r: f64| {
        samples
            .iter()
            .find(|s| s.method == format!("Courant r = {r}") && s.setting == setting)
            .map_or(f64::NAN, |s| s.error)
    };
    let conclusion = format!(
        "the wave scenes use r = c·dt/h = 0.5 (cell 0.01 m, dt 0.01 s, c 0.5 m/s). The error \
         falls as h² on every curve, and at a given grid a larger r is more accurate (at \
         {setting}: r = 0.25 {:.1e}, 0.5 {:.1e}, 0.7 {:.1e}: the leapfrog's time error cancels \
         part of the grid's dispersion) and cheaper (fewer steps). r = 0.7 sits 1 % under the \
         1/√2 stability limit, with no room for the velocity kicks of strokes and rain; r = 0.5 \
         keeps that margin at a period error under 0.1 % from 64 cells per metre",
        at(0.25),
        at(0.5),
        at(0.7)
    );
    Study {
        name: NAME,
        title: format!(
            "Height field: ({M},{N}) standing wave in a {LX} m × {LZ} m basin, period vs 2π/(c·k)"
        ),
        error_label: "relative period error".into(),
        error2_label: None,
        samples,
        conclusion,
    }
}

/// Bessel J0 (Abramowitz & Stegun 9.4.1 and 9.4.3; absolute error under 5e-8).
fn bessel_j0(x: f64) -> f64 {
    let x = x.abs();
    if x <= 3.0 {
        let y = (x / 3.0).powi(2);
        1.0 + y
            * (-2.2499997
                + y * (1.2656208
                    + y * (-0.3163866 + y * (0.0444479 + y * (-0.0039444 + y * 0.00021)))))
    } else {
        let y = 3.0 / x;
        let f0 = 0.79788456
            + y * (-0.00000077
                + y * (-0.00552740
                    + y * (-0.00009512 + y * (0.00137237 + y * (-0.00072805 + y * 0.00014476)))));
        let t0 = x - std::f64::consts::FRAC_PI_4
            + y * (-0.04166397
                + y * (-0.00003954
                    + y * (0.00262573 + y * (-0.00054125 + y * (-0.00029333 + y * 0.00013558)))));
        f0 * t0.cos() / x.sqrt()
    }
}

/// The continuum wave equation's solution from a Gaussian bump `exp(−r²/2σ²)` at rest, by its
/// Hankel transform: `u(r, t) = σ² ∫ exp(−k²σ²/2)·cos(c·k·t)·J0(k·r)·k dk`.
fn ring_exact(r: f64, t: f64, sigma: f64) -> f64 {
    let (n, k_max) = (3000, 9.0 / sigma);
    let dk = k_max / n as f64;
    (1..n)
        .map(|i| {
            let k = i as f64 * dk;
            (-0.5 * (k * sigma).powi(2)).exp() * (C * k * t).cos() * bessel_j0(k * r) * k
        })
        .sum::<f64>()
        * dk
        * sigma
        * sigma
}

/// The outgoing ring's peak radius at time t in the continuum, to 1e-6 σ.
fn ring_exact_peak(t: f64, sigma: f64) -> f64 {
    let (mut lo, mut hi) = (C * t - 3.0 * sigma, C * t + 3.0 * sigma);
    let samples = 120;
    for _ in 0..4 {
        let step = (hi - lo) / samples as f64;
        let best = (0..=samples)
            .map(|i| lo + i as f64 * step)
            .max_by(|&a, &b| ring_exact(a, t, sigma).total_cmp(&ring_exact(b, t, sigma)))
            .expect("samples");
        (lo, hi) = (best - step, best + step);
    }
    0.5 * (lo + hi)
}

/// Ring times, s, and width, m.
const RING_T: (f64, f64) = (1.2, 2.0);
const RING_SIGMA: f64 = 0.04;

/// Seconds spent stepping, and the ring's speed between the two times relative to the exact one.
fn ring(h: f64, courant: f64, exact_speed: f64) -> (f64, f64) {
    // Room for the ring to reach C·t2 + 3σ before the edges reflect it.
    let n = (2.0 * (C * RING_T.1 + 6.0 * RING_SIGMA) / h).ceil() as usize / 2 * 2;
    let dt = courant * h / C;
    let mut f = HeightField::with_parameters(n, n, h, C, dt, 1.0);
    f.set_initial(&Initial::Bump {
        amplitude: 1.0,
        centre: [0.0, 0.0],
        width: RING_SIGMA,
    });
    let steps = |t: f64| (t / dt).round() as usize;
    let t0 = Instant::now();
    (0..steps(RING_T.0)).for_each(|_| f.step());
    let mut stepping = t0.elapsed().as_secs_f64();
    let r1 = f.ring_radius();
    let t1 = Instant::now();
    (steps(RING_T.0)..steps(RING_T.1)).for_each(|_| f.step());
    stepping += t1.elapsed().as_secs_f64();
    let r2 = f.ring_radius();
    let elapsed = (steps(RING_T.1) - steps(RING_T.0)) as f64 * dt;
    (stepping, ((r2 - r1) / elapsed / exact_speed - 1.0).abs())
}

pub fn ring_study(quick: bool) -> Study {
    let exact_speed = (ring_exact_peak(RING_T.1, RING_SIGMA)
        - ring_exact_peak(RING_T.0, RING_SIGMA))
        / (RING_T.1 - RING_T.0);
    let cells: &[f64] = if quick {
        &[0.02, 0.01]
    } else {
        &[0.02, 0.01, 0.005, 0.0025]
    };
    let mut samples = Vec::new();
    for courant in [0.25, 0.5, 0.7] {
        for &h in cells {
            let (wall, error) = ring(h, courant, exact_speed);
            samples.push(Sample::new(
                &format!("Courant r = {courant}"),
                format!("cell {:.1} mm (σ/h = {:.0})", 1e3 * h, RING_SIGMA / h),
                wall,
                error,
            ));
        }
    }
    let at = |r: f64, h: f64| {
        samples
            .iter()
            .find(|s| {
                s.method == format!("Courant r = {r}")
                    && s.setting.starts_with(&format!("cell {:.1} mm", 1e3 * h))
            })
            .map_or(f64::NAN, |s| s.error)
    };
    let conclusion = format!(
        "the wave scenes' 0.01 m cells at r = 0.5 put a ring of σ = 4 cells within {:.2} % of \
         the continuum's speed ({exact_speed:.5} m/s between t = {} and {} s, from the Hankel \
         transform); the grid's dispersion slows short waves: the error falls with finer cells \
         and with larger r, as for the standing wave",
        100.0 * at(0.5, 0.01),
        RING_T.0,
        RING_T.1
    );
    Study {
        name: RING,
        title: format!(
            "Height field: Gaussian ring (σ = {RING_SIGMA} m) speed vs the continuum solution"
        ),
        error_label: "relative error of the ring's speed".into(),
        error2_label: None,
        samples,
        conclusion,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bessel_j0_matches_known_values() {
        // J0(0) = 1, first zero 2.404825557695773, J0(10) = -0.245935764451348.
        assert!((bessel_j0(0.0) - 1.0).abs() < 1e-7);
        assert!(bessel_j0(2.404825557695773).abs() < 1e-7);
        assert!((bessel_j0(10.0) + 0.245935764451348).abs() < 1e-7);
    }

    #[test]
    fn the_exact_ring_starts_as_the_gaussian() {
        for r in [0.0, 0.02, 0.05, 0.1] {
            let g = (-0.5 * (r / RING_SIGMA).powi(2)).exp();
            assert!((ring_exact(r, 0.0, RING_SIGMA) - g).abs() < 1e-6, "r {r}");
        }
    }

    #[test]
    fn the_period_error_falls_with_resolution_at_second_order() {
        let (_, coarse) = standing(16, 0.5);
        let (_, fine) = standing(32, 0.5);
        let order = (coarse / fine).log2();
        assert!(
            (1.7..2.3).contains(&order),
            "{coarse:e} → {fine:e}: order {order}"
        );
    }
}

//! Height-field water: the period of a standing wave against the continuum wave equation's
//! `T = 2π/(c·k)`, across grid resolutions (one curve per Courant number). The grid's own
//! dispersion makes short waves slow; finer grids and Courant numbers near the limit shrink it.

use std::f64::consts::{PI, TAU};
use std::time::Instant;

use super::{Sample, Study};
use crate::sim::heightfield::{HeightField, standing_mode};

/// The basin, m, and the wave speed, m/s (the built-in wave scenes' speed).
const LX: f64 = 1.0;
const LZ: f64 = 0.75;
const C: f64 = 0.5;
/// The (3, 2) mode, as in `waves-standing`.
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
        name: "surface",
        title: format!(
            "Height field: ({M},{N}) standing wave in a {LX} m × {LZ} m basin, period vs 2π/(c·k)"
        ),
        error_label: "relative period error".into(),
        error2_label: None,
        samples,
        conclusion,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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

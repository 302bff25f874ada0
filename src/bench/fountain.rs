//! Fountain: the particle integrator against the analytic parabola. The exact update for
//! constant gravity is right to round-off at any step; semi-implicit Euler (the corrected form of
//! the thesis's update) is first order, its position off by ½·g·dt·t.

use glam::DVec3;

use super::{Sample, Study, timed};
use crate::sim::particles::{Integrator, Particle, ParticleSystem};
use crate::sim::rng::SimRng;

/// The study's name: its table, and its files in `bench --out`.
pub const NAME: &str = "fountain";

const GRAVITY: f64 = 9.81;
/// Flight time of every particle, s.
const FLIGHT: f64 = 2.0;

/// `particles` launched from the origin at seeded velocities like the fountain's (up 3–6 m/s,
/// sideways ±1 m/s), flown for `FLIGHT` seconds in steps of `dt`. Returns the worst position
/// error relative to the distance flown.
fn flight(integrator: Integrator, dt: f64, particles: usize) -> f64 {
    let mut sys = ParticleSystem::new(DVec3::new(0.0, -GRAVITY, 0.0), f64::NEG_INFINITY);
    sys.integrator = integrator;
    let mut rng = SimRng::new(5);
    let mut v0 = Vec::with_capacity(particles);
    for _ in 0..particles {
        let v = DVec3::new(
            rng.unit() * 2.0 - 1.0,
            3.0 + 3.0 * rng.unit(),
            rng.unit() * 2.0 - 1.0,
        );
        v0.push(v);
        sys.spawn(Particle::new(DVec3::ZERO, v, 1.0));
    }
    let steps = (FLIGHT / dt).round() as usize;
    for _ in 0..steps {
        sys.step(dt);
    }
    let t = steps as f64 * dt;
    let g = DVec3::new(0.0, -GRAVITY, 0.0);
    sys.particles()
        .iter()
        .zip(&v0)
        .map(|(p, &v)| {
            let exact = v * t + 0.5 * g * t * t;
            (p.pos - exact).length() / exact.length()
        })
        .fold(0.0, f64::max)
}

pub fn study(quick: bool) -> Study {
    let particles = if quick { 20_000 } else { 100_000 };
    let rates: &[u32] = if quick {
        &[15, 60, 240]
    } else {
        &[15, 30, 60, 120, 240, 480, 960]
    };
    let mut samples = Vec::new();
    for (method, integrator) in [
        ("exact (constant g)", Integrator::Exact),
        ("semi-implicit Euler", Integrator::SemiImplicitEuler),
    ] {
        for &rate in rates {
            let dt = 1.0 / rate as f64;
            let (wall, error) = timed(|| flight(integrator, dt, particles));
            samples.push(Sample::new(method, format!("dt = 1/{rate} s"), wall, error));
        }
    }
    let worst = |method: &str| {
        samples
            .iter()
            .filter(|s| s.method == method)
            .map(|s| s.error)
            .fold(0.0f64, f64::max)
    };
    let euler: Vec<&Sample> = samples
        .iter()
        .filter(|s| s.method == "semi-implicit Euler")
        .collect();
    let conclusion = format!(
        "the fountain scene uses the exact update at dt = 0.01 s (the thesis's step): its \
         error is round-off at every step tried (worst {:.1e}), so the step is chosen for the \
         frame rate alone; semi-implicit Euler is first order, {:.2} % at {} down to {:.3} % \
         at {}, at the same cost per step",
        worst("exact (constant g)"),
        100.0 * euler[0].error,
        euler[0].setting,
        100.0 * euler[euler.len() - 1].error,
        euler[euler.len() - 1].setting,
    );
    Study {
        name: NAME,
        title: format!("Fountain: {particles} particles, {FLIGHT} s flight, against the parabola"),
        error_label: "worst position error / distance flown".into(),
        error2_label: None,
        samples,
        conclusion,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_is_round_off_and_euler_is_first_order() {
        let exact = flight(Integrator::Exact, 1.0 / 30.0, 100);
        assert!(exact < 1e-12, "{exact:e}");
        let (coarse, fine) = (
            flight(Integrator::SemiImplicitEuler, 1.0 / 30.0, 100),
            flight(Integrator::SemiImplicitEuler, 1.0 / 60.0, 100),
        );
        // Halving dt halves a first-order error.
        assert!((coarse / fine - 2.0).abs() < 0.05, "{coarse} / {fine}");
    }
}

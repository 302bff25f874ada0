//! A Reeves (1983) particle system: particles are born, move under constant gravity, and die.
//!
//! Used by the fountain and, later, by the rain of the wave scenes. The system knows nothing of
//! how particles are emitted (the caller spawns them) nor of what kills them besides age and the
//! floor (the caller may remove more with `retain`), so both scenes share one integrator.

use glam::DVec3;
use rayon::prelude::*;

/// Below this many particles a parallel update costs more in scheduling than it saves.
const PARALLEL_MIN: usize = 8192;

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Particle {
    /// Position, metres.
    pub pos: DVec3,
    /// Velocity, m/s.
    pub vel: DVec3,
    /// Diameter, metres.
    pub size: f32,
    /// Seconds since birth.
    pub age: f64,
    /// Seconds it may live; `None` lives until something else kills it (the thesis's
    /// "lives forever" flag).
    pub lifetime: Option<f64>,
}

impl Particle {
    pub fn new(pos: DVec3, vel: DVec3, size: f32) -> Self {
        Self {
            pos,
            vel,
            size,
            age: 0.0,
            lifetime: None,
        }
    }
}

/// How a step moves the particles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Integrator {
    /// `x += v·dt + ½·g·dt²; v += g·dt`: exact for constant gravity, whatever the step.
    #[default]
    Exact,
    /// `v += g·dt; x += v·dt`: first order, off by ½·g·dt·t in position. Kept to show (in
    /// `splash bench fountain`) what the exact update buys.
    SemiImplicitEuler,
}

#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct ParticleSystem {
    particles: Vec<Particle>,
    /// Acceleration, m/s².
    gravity: DVec3,
    pub integrator: Integrator,
    /// Particles with `pos.y` below this die.
    floor: f64,
    /// Particle-steps integrated so far (a work counter, not physics).
    pub steps_done: u64,
    pub born: u64,
    pub died: u64,
}

impl ParticleSystem {
    pub fn new(gravity: DVec3, floor: f64) -> Self {
        Self {
            particles: Vec::new(),
            gravity,
            integrator: Integrator::Exact,
            floor,
            steps_done: 0,
            born: 0,
            died: 0,
        }
    }

    pub fn particles(&self) -> &[Particle] {
        &self.particles
    }

    pub fn len(&self) -> usize {
        self.particles.len()
    }

    pub fn is_empty(&self) -> bool {
        self.particles.is_empty()
    }

    /// Whether a restored system could be the one `like` (built from the same scene) became:
    /// the same gravity, floor and integrator, at most `most` particles, each finite, within
    /// `reach` m of the origin on every axis, and of a finite age. The problem, said, if not.
    pub fn check_like(&self, like: &ParticleSystem, most: f64, reach: f64) -> Result<(), String> {
        let rules =
            |s: &ParticleSystem| (s.gravity.to_array().map(f64::to_bits), s.floor.to_bits());
        if rules(self) != rules(like) || self.integrator != like.integrator {
            return Err(format!(
                "the saved particles fall under gravity {:?} to a floor at {:?} m; this scene's, {:?} to {:?} m",
                self.gravity.to_array(),
                self.floor,
                like.gravity.to_array(),
                like.floor
            ));
        }
        if self.len() as f64 > most {
            return Err(format!(
                "the saved state has {} particles alive; this scene never has more than {most}",
                self.len()
            ));
        }
        // The bound is loose, but a particle exactly at its apex may round past it.
        let reach = reach * (1.0 + 1e-9) + 1e-9;
        let sane = |p: &Particle| {
            let far = p.pos.abs().max_element();
            far <= reach
                && p.vel.is_finite()
                && p.age.is_finite()
                && p.age >= 0.0
                && p.lifetime.is_none_or(f64::is_finite)
        };
        match self.particles.iter().position(|p| !sane(p)) {
            Some(i) => Err(format!(
                "the saved particle {i} is at {:?} m (this scene's reach {reach:.3} m) with velocity {:?} m/s and age {:?} s",
                self.particles[i].pos.to_array(),
                self.particles[i].vel.to_array(),
                self.particles[i].age
            )),
            None => Ok(()),
        }
    }

    pub fn spawn(&mut self, p: Particle) {
        self.particles.push(p);
        self.born += 1;
    }

    /// Advance every particle by `dt` and remove the dead, keeping birth order (the draw order,
    /// which alpha blending makes visible).
    ///
    /// For constant acceleration `x += v·dt + ½·g·dt²; v += g·dt` is the exact solution, so the
    /// trajectories are parabolas to round-off whatever the step (the thesis's `v_y −= g` per step
    /// was off by a factor 1/dt; semi-implicit Euler would be first-order wrong by ½·g·dt·t).
    pub fn step(&mut self, dt: f64) {
        let g = self.gravity;
        let half_g_dt2 = 0.5 * g * dt * dt;
        let g_dt = g * dt;
        let euler = self.integrator == Integrator::SemiImplicitEuler;
        let advance = |p: &mut Particle| {
            if euler {
                p.vel += g_dt;
                p.pos += p.vel * dt;
            } else {
                p.pos += p.vel * dt + half_g_dt2;
                p.vel += g_dt;
            }
            p.age += dt;
        };
        if self.particles.len() >= PARALLEL_MIN {
            self.particles
                .par_iter_mut()
                .with_min_len(PARALLEL_MIN / 4)
                .for_each(advance);
        } else {
            self.particles.iter_mut().for_each(advance);
        }
        self.steps_done += self.particles.len() as u64;
        let floor = self.floor;
        self.retain(|p| p.pos.y >= floor && p.lifetime.is_none_or(|l| p.age < l));
    }

    /// Keep only the particles for which `keep` is true (in order); counts the rest as deaths.
    pub fn retain(&mut self, keep: impl FnMut(&Particle) -> bool) {
        let before = self.particles.len();
        self.particles.retain(keep);
        self.died += (before - self.particles.len()) as u64;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: DVec3 = DVec3::new(0.0, -9.81, 0.0);

    #[test]
    fn trajectory_is_the_analytic_parabola() {
        let v0 = DVec3::new(1.3, 6.0, -0.7);
        let mut s = ParticleSystem::new(G, -1e9);
        s.spawn(Particle::new(DVec3::ZERO, v0, 0.01));
        let dt = 0.01;
        let mut worst = 0.0f64;
        for n in 1..=500 {
            s.step(dt);
            let t = n as f64 * dt;
            let exact = v0 * t + 0.5 * G * t * t;
            let p = s.particles()[0];
            worst = worst.max((p.pos - exact).length() / exact.length().max(1.0));
            assert!((p.vel - (v0 + G * t)).length() < 1e-12);
        }
        // 500 steps of a few ulps each: round-off, not truncation (Euler would be ~0.1 m off).
        assert!(worst < 1e-13, "relative error {worst}");
    }

    #[test]
    fn dies_below_floor_and_by_age() {
        let mut s = ParticleSystem::new(G, 0.0);
        s.spawn(Particle::new(DVec3::ZERO, DVec3::new(0.0, -1.0, 0.0), 0.01));
        let mut aged = Particle::new(DVec3::ZERO, DVec3::new(0.0, 100.0, 0.0), 0.01);
        aged.lifetime = Some(0.015);
        s.spawn(aged);
        s.spawn(Particle::new(
            DVec3::ZERO,
            DVec3::new(0.0, 100.0, 0.0),
            0.01,
        ));
        s.step(0.01);
        assert_eq!(s.len(), 2);
        s.step(0.01);
        assert_eq!(s.len(), 1);
        assert_eq!((s.born, s.died), (3, 2));
    }

    #[test]
    fn parallel_update_is_bit_identical_to_serial() {
        let make = || {
            let mut s = ParticleSystem::new(G, -1e9);
            for i in 0..(3 * PARALLEL_MIN) {
                let a = i as f64 * 0.37;
                s.spawn(Particle::new(
                    DVec3::ZERO,
                    DVec3::new(a.cos(), 5.0, a.sin()),
                    0.01,
                ));
            }
            s
        };
        let run = |threads| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut s = make();
            pool.install(|| (0..50).for_each(|_| s.step(0.013)));
            s.particles().to_vec()
        };
        assert_eq!(run(1), run(2));
    }
}

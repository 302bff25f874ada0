//! The two-layer fountain of the thesis (chapter 4), on top of the particle system.

use glam::DVec3;

use super::particles::{Particle, ParticleSystem};
use super::rng::SimRng;
use super::{Counters, SimError, Simulation, StateError};
use crate::draw::{DrawData, PointSprite};
use crate::scene;

pub struct Fountain {
    cfg: scene::Fountain,
    system: ParticleSystem,
    rng: SimRng,
    steps: u64,
    split: BatchSplit,
    /// Particles born into each layer so far.
    pub born_per_layer: Vec<u64>,
}

impl Fountain {
    pub fn new(cfg: &scene::Fountain) -> Self {
        let shares: Vec<u64> = cfg.layers.iter().map(|l| l.share as u64).collect();
        Self {
            system: ParticleSystem::new(DVec3::new(0.0, -cfg.gravity, 0.0), cfg.floor),
            rng: SimRng::new(cfg.seed),
            steps: 0,
            split: BatchSplit::new(cfg.batch_size as u64, &shares),
            born_per_layer: vec![0; cfg.layers.len()],
            cfg: cfg.clone(),
        }
    }

    pub fn particles(&self) -> &ParticleSystem {
        &self.system
    }

    fn emit_batch(&mut self) {
        let counts = self.split.next_batch();
        for (i, &n) in counts.iter().enumerate() {
            let layer = &self.cfg.layers[i];
            for _ in 0..n {
                // Draw order is fixed (azimuth, speed, elevation) so a seed means one fountain.
                let azimuth = std::f64::consts::TAU * self.rng.unit();
                let speed = self.rng.vary(layer.speed, layer.speed_variance);
                let elevation = self
                    .rng
                    .vary(layer.elevation_deg, layer.elevation_variance_deg)
                    .to_radians();
                let (se, ce) = elevation.sin_cos();
                let (sa, ca) = azimuth.sin_cos();
                let vel = speed * DVec3::new(ce * ca, se, ce * sa);
                self.system
                    .spawn(Particle::new(DVec3::ZERO, vel, self.cfg.point_size));
            }
            self.born_per_layer[i] += n;
        }
    }
}

/// What changes as a fountain runs.
#[derive(serde::Serialize, serde::Deserialize)]
struct FountainState {
    system: ParticleSystem,
    rng: SimRng,
    steps: u64,
    split: BatchSplit,
    born_per_layer: Vec<u64>,
}

impl Fountain {
    /// A restored state checked against this scene as a scene file is: its layers, a batch
    /// split that hands out `batch_size` a batch, and particles as many and as near as the
    /// fountain's flight allows (`scene::Fountain::launch`).
    fn check_state(&self, s: &FountainState) -> Result<(), StateError> {
        if s.born_per_layer.len() != self.cfg.layers.len() || s.split.shares != self.split.shares {
            return Err(StateError(format!(
                "the saved fountain has {} layers with other shares; this scene has {}",
                s.born_per_layer.len(),
                self.cfg.layers.len()
            )));
        }
        s.split.check_like(&self.split).map_err(StateError)?;
        let most = self.cfg.most_alive().unwrap_or(0.0);
        let reach = self.cfg.launch().flight().map_or(0.0, |f| f.reach);
        s.system
            .check_like(&self.system, most, reach)
            .map_err(StateError)
    }
}

impl Simulation for Fountain {
    fn save_state(&self) -> Vec<u8> {
        super::encode(&FountainState {
            system: self.system.clone(),
            rng: self.rng.clone(),
            steps: self.steps,
            split: self.split.clone(),
            born_per_layer: self.born_per_layer.clone(),
        })
    }

    fn load_state(&mut self, bytes: &[u8]) -> Result<(), StateError> {
        let s: FountainState = super::decode(bytes)?;
        self.check_state(&s)?;
        self.system = s.system;
        self.rng = s.rng;
        self.steps = s.steps;
        self.split = s.split;
        self.born_per_layer = s.born_per_layer;
        Ok(())
    }

    fn step(&mut self) -> Result<(), SimError> {
        if self.steps.is_multiple_of(self.cfg.batch_every as u64) {
            self.emit_batch();
        }
        self.system.step(self.cfg.dt);
        self.steps += 1;
        Ok(())
    }

    fn time(&self) -> f64 {
        self.steps as f64 * self.cfg.dt
    }

    fn draw(&self, out: &mut DrawData) {
        let colour = self.cfg.colour;
        out.points
            .extend(self.system.particles().iter().map(|p| PointSprite {
                pos: p.pos.as_vec3().to_array(),
                size: p.size,
                colour,
            }));
    }

    fn counters(&self) -> Counters {
        Counters {
            steps: self.steps,
            particles: self.system.len() as u64,
            particle_steps: self.system.steps_done,
            born: self.system.born,
            died: self.system.died,
            ..Default::default()
        }
    }
}

/// Splits every batch of `n` particles between layers in proportion to integer shares, exactly:
/// each batch has exactly `n`, and after any number of batches each layer's total is within one
/// particle of its exact share (after 3 batches of 80 at 2 : 1, exactly 160 : 80). A Bresenham
/// accumulator per layer carries the fractions from batch to batch instead of rounding them away.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BatchSplit {
    n: u64,
    shares: Vec<u64>,
    total: i64,
    acc: Vec<i64>,
}

impl BatchSplit {
    pub fn new(n: u64, shares: &[u64]) -> Self {
        Self {
            n,
            shares: shares.to_vec(),
            total: shares.iter().sum::<u64>() as i64,
            acc: vec![0; shares.len()],
        }
    }

    /// Whether a restored split is one `like` (this scene's, as built) can become: the same
    /// batch and shares, and accumulators where `next_batch` keeps them: each in
    /// [−total, total), zero for a layer without a share, all summing to zero (each batch adds
    /// n·total and hands out n particles of `total` each). Anything else could hand out any
    /// number of particles, or overflow.
    fn check_like(&self, like: &BatchSplit) -> Result<(), String> {
        if (self.n, &self.shares, self.total) != (like.n, &like.shares, like.total)
            || self.acc.len() != self.shares.len()
        {
            return Err(format!(
                "the saved batch split hands out {} particles a batch over {} layers (total share {}); this scene's fountain.batch_size is {} over {} (total {})",
                self.n,
                self.acc.len(),
                self.total,
                like.n,
                like.shares.len(),
                like.total
            ));
        }
        let t = self.total;
        let fits = self
            .acc
            .iter()
            .zip(&self.shares)
            .all(|(&a, &s)| (-t..t).contains(&a) && (s > 0 || a == 0));
        if !fits || self.acc.iter().sum::<i64>() != 0 {
            return Err(format!(
                "the saved batch split's accumulators are not ones a run reaches (each in [−{t}, {t}), summing to 0)"
            ));
        }
        Ok(())
    }

    pub fn next_batch(&mut self) -> Vec<u64> {
        let mut counts = vec![0u64; self.shares.len()];
        let mut given = 0u64;
        for (i, &s) in self.shares.iter().enumerate() {
            self.acc[i] += (self.n * s) as i64;
            if self.acc[i] > 0 {
                let c = self.acc[i] / self.total;
                counts[i] = c as u64;
                self.acc[i] -= c * self.total;
                given += c as u64;
            }
        }
        // Hand the rest to the layers owed the most (ties to the lower index).
        for _ in given..self.n {
            let i = (0..self.acc.len())
                .filter(|&i| self.shares[i] > 0)
                .max_by(|&a, &b| self.acc[a].cmp(&self.acc[b]).then(b.cmp(&a)))
                .expect("validated: total share > 0");
            counts[i] += 1;
            self.acc[i] -= self.total;
        }
        counts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thesis_split_is_exact() {
        let mut s = BatchSplit::new(80, &[2, 1]);
        let mut totals = [0u64; 2];
        for b in 1..=300u64 {
            let c = s.next_batch();
            assert_eq!(c.iter().sum::<u64>(), 80);
            assert!((53..=54).contains(&c[0]), "{c:?}");
            totals[0] += c[0];
            totals[1] += c[1];
            if b % 3 == 0 {
                assert_eq!(totals, [160 * b / 3, 80 * b / 3]);
            }
        }
    }

    #[test]
    fn any_split_stays_within_one_of_exact() {
        for (n, shares) in [
            (7u64, vec![3u64, 0, 5, 1]),
            (1, vec![1, 1, 1]),
            (100, vec![1]),
        ] {
            let total: u64 = shares.iter().sum();
            let mut s = BatchSplit::new(n, &shares);
            let mut born = vec![0u64; shares.len()];
            for b in 1..=500u64 {
                let c = s.next_batch();
                assert_eq!(c.iter().sum::<u64>(), n);
                for i in 0..shares.len() {
                    born[i] += c[i];
                    let exact = (b * n * shares[i]) as f64 / total as f64;
                    assert!(
                        (born[i] as f64 - exact).abs() <= 1.0,
                        "{shares:?} {b} {born:?}"
                    );
                }
            }
        }
    }

    fn thesis() -> scene::Fountain {
        scene::Fountain::default()
    }

    #[test]
    fn batches_of_80_every_4_steps() {
        let mut f = Fountain::new(&thesis());
        for step in 0..40u64 {
            f.step().unwrap();
            let batches = step / 4 + 1;
            assert_eq!(f.counters().born, 80 * batches);
        }
        assert_eq!(f.born_per_layer.iter().sum::<u64>(), 800);
    }

    #[test]
    fn every_particle_follows_its_parabola() {
        let cfg = thesis();
        let mut f = Fountain::new(&cfg);
        f.step().unwrap();
        let g = DVec3::new(0.0, -cfg.gravity, 0.0);
        // Launch velocities: one step of gravity ago.
        let v0: Vec<DVec3> = f
            .particles()
            .particles()
            .iter()
            .map(|p| p.vel - g * cfg.dt)
            .collect();
        for _ in 0..49 {
            f.step().unwrap();
        }
        // The first 80 particles are still the oldest and in birth order (retain keeps order).
        let t = f.time();
        for (p, v) in f.particles().particles().iter().zip(&v0) {
            let exact = *v * t + 0.5 * g * t * t;
            assert!((p.pos - exact).length() < 1e-13, "{:?} vs {exact:?}", p.pos);
        }
    }

    #[test]
    fn population_levels_off_at_births_times_flight_time() {
        let cfg = thesis();
        let mut f = Fountain::new(&cfg);
        let mut counts = Vec::new();
        for _ in 0..600 {
            f.step().unwrap();
            counts.push(f.counters().particles as f64);
        }
        // Steady state: births per second × mean flight time 2·v·sin(el)/g per layer.
        let rate = cfg.batch_size as f64 / (cfg.batch_every as f64 * cfg.dt);
        let total_share: f64 = cfg.layers.iter().map(|l| l.share as f64).sum();
        let expected: f64 = cfg
            .layers
            .iter()
            .map(|l| {
                let flight = 2.0 * l.speed * l.elevation_deg.to_radians().sin() / cfg.gravity;
                rate * l.share as f64 / total_share * flight
            })
            .sum();
        let late = &counts[300..];
        let mean = late.iter().sum::<f64>() / late.len() as f64;
        let spread = late.iter().fold(0.0f64, |m, c| m.max((c - mean).abs()));
        // Variances of speed/angle shift the mean flight time by well under 2 %; the count
        // within a batch period swings by one batch (80).
        assert!(
            (mean - expected).abs() / expected < 0.02,
            "{mean} vs {expected}"
        );
        assert!(spread <= 80.0, "spread {spread}");
        assert!(counts[20] < mean * 0.5, "still growing early on");
    }

    /// What validation bounds is what runs: the particles alive never outnumber
    /// `scene::Fountain::most_alive` nor leave its reach, here or deep below the nozzle.
    #[test]
    fn the_population_and_its_reach_stay_within_the_scene_bounds() {
        for (floor, gravity) in [(0.0, 9.81), (-3.0, 2.5), (0.5, 9.81)] {
            let cfg = scene::Fountain {
                floor,
                gravity,
                ..thesis()
            };
            let most = cfg.most_alive().unwrap();
            let reach = cfg.launch().flight().unwrap().reach;
            let mut f = Fountain::new(&cfg);
            for _ in 0..1500 {
                f.step().unwrap();
                assert!(f.counters().particles as f64 <= most, "{floor} {gravity}");
            }
            let far = f.particles().particles().iter();
            let far = far.map(|p| p.pos.abs().max_element()).fold(0.0, f64::max);
            assert!(far <= reach, "{far} beyond {reach}");
        }
    }

    /// A state edited after it was saved is refused naming what is wrong, never run.
    #[test]
    fn a_restored_state_is_checked_against_the_scene() {
        let cfg = thesis();
        let mut f = Fountain::new(&cfg);
        (0..150).for_each(|_| f.step().unwrap());
        let saved = f.save_state();
        let load = |edit: fn(&mut FountainState)| {
            let mut s: FountainState = postcard::from_bytes(&saved).unwrap();
            edit(&mut s);
            let mut fresh = Fountain::new(&cfg);
            fresh
                .load_state(&super::super::encode(&s))
                .map_err(|e| e.to_string())
        };
        load(|_| {}).unwrap();
        type Edit = fn(&mut FountainState);
        let cases: [(Edit, &str); 7] = [
            (|s| s.split.n = 1 << 40, "fountain.batch_size is 80"),
            (|s| s.split.n = u64::MAX, "hands out 18446744073709551615"),
            (|s| s.split.acc[0] = i64::MAX, "accumulators"),
            (
                |s| (s.split.acc[0], s.split.acc[1]) = (600, -600),
                "accumulators",
            ),
            (
                |s| {
                    s.system.spawn(Particle::new(
                        DVec3::new(0.0, 1e300, 0.0),
                        DVec3::ZERO,
                        0.01,
                    ))
                },
                "reach",
            ),
            (
                |s| {
                    (0..200_000).for_each(|_| {
                        s.system
                            .spawn(Particle::new(DVec3::ZERO, DVec3::ZERO, 0.01))
                    })
                },
                "never has more than 2480",
            ),
            (
                |s| s.system = ParticleSystem::new(DVec3::new(0.0, 9.81, 0.0), 0.0),
                "gravity",
            ),
        ];
        for (i, (edit, says)) in cases.into_iter().enumerate() {
            let e = load(edit).unwrap_err();
            assert!(e.contains(says), "case {i}: {e}");
        }
    }

    #[test]
    fn same_seed_same_particles_other_seed_differs() {
        let run = |seed| {
            let mut cfg = thesis();
            cfg.seed = seed;
            let mut f = Fountain::new(&cfg);
            (0..100).for_each(|_| f.step().unwrap());
            f.particles().particles().to_vec()
        };
        assert_eq!(run(3), run(3));
        assert_ne!(run(3), run(4));
    }
}

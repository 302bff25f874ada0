//! 2D SPH scenes (thesis ch. 6): the falling square, the dam break and the emitter.

pub mod grid;
pub mod kernels;
pub mod solver;
pub mod validation;

use glam::DVec2;

use super::{Counters, ParticleFields, SimError, Simulation, StateError};
use crate::draw::{DrawData, PointSprite};
use crate::scene::{self, ColourBy};
use solver::Solver;

pub struct SphSim {
    pub solver: Solver,
    cfg: scene::Sph,
    steps: u64,
    emitted: u64,
    /// Emissions owed from fractional rates.
    carry: f64,
    colour_range: [f64; 2],
    point_size: f32,
    last_substeps: u32,
}

impl SphSim {
    pub fn new(cfg: &scene::Sph) -> SphSim {
        let solver = Solver::new(cfg);
        let h = cfg.fluid_height();
        let colour_range = cfg.colour_range.unwrap_or(match cfg.colour_by {
            ColourBy::Speed => [0.0, cfg.expected_max_speed()],
            ColourBy::Density => [0.98 * cfg.rest_density, 1.02 * cfg.rest_density],
            ColourBy::Pressure => [0.0, cfg.rest_density * cfg.gravity.abs() * h],
        });
        SphSim {
            point_size: cfg.point_size.unwrap_or(1.5 * cfg.spacing as f32),
            solver,
            cfg: cfg.clone(),
            steps: 0,
            emitted: 0,
            carry: 0.0,
            colour_range,
            last_substeps: 0,
        }
    }

    fn emit(&mut self, t0: f64, t1: f64) {
        let Some(e) = &self.cfg.emitter else {
            return;
        };
        if t1 <= e.start {
            return;
        }
        self.carry += e.rate * (t1 - t0.max(e.start));
        let (s, c) = e.direction_deg.to_radians().sin_cos();
        let dir = DVec2::new(c, s);
        while self.carry >= 1.0 && (self.solver.len() as u64) < e.max_particles as u64 {
            self.carry -= 1.0;
            // Born where it would be by now had it left the nozzle on time, so a stream of
            // particles keeps its spacing whatever the step.
            let late = self.carry / e.rate;
            let p = DVec2::from(e.position) + dir * (e.speed * late);
            self.solver.add_particle(p, dir * e.speed);
            self.emitted += 1;
        }
        if self.solver.len() as u64 >= e.max_particles as u64 {
            self.carry = 0.0;
        }
    }
}

/// What changes as an SPH scene runs.
#[derive(serde::Serialize, serde::Deserialize)]
struct SphState {
    solver: solver::SolverState,
    steps: u64,
    emitted: u64,
    carry: f64,
    last_substeps: u32,
}

impl Simulation for SphSim {
    fn save_state(&self) -> Vec<u8> {
        super::encode(&SphState {
            solver: self.solver.state(),
            steps: self.steps,
            emitted: self.emitted,
            carry: self.carry,
            last_substeps: self.last_substeps,
        })
    }

    fn load_state(&mut self, bytes: &[u8]) -> Result<(), StateError> {
        let s: SphState = super::decode(bytes)?;
        self.solver.restore(s.solver)?;
        self.steps = s.steps;
        self.emitted = s.emitted;
        self.carry = s.carry;
        self.last_substeps = s.last_substeps;
        Ok(())
    }

    fn step(&mut self) -> Result<(), SimError> {
        let t0 = self.solver.time;
        let t1 = (self.steps + 1) as f64 * self.cfg.dt;
        self.emit(t0, t1);
        self.last_substeps = self.solver.advance_to(t1, self.cfg.max_substeps)?;
        self.steps += 1;
        Ok(())
    }

    fn end_frame(&mut self) -> Result<(), SimError> {
        self.solver.check()
    }

    fn time(&self) -> f64 {
        self.solver.time
    }

    fn draw(&self, out: &mut DrawData) {
        let s = &self.solver;
        // The walls' particles, dim, so the box is visible.
        let wall_size = s.spacing as f32;
        out.points
            .extend(s.wall_particles().iter().map(|p| PointSprite {
                pos: [p.x as f32, p.y as f32, 0.0],
                size: wall_size,
                colour: [0.35, 0.38, 0.45, 1.0],
            }));
        let [lo, hi] = self.colour_range;
        out.points.extend((0..s.len()).map(|i| {
            let value = match self.cfg.colour_by {
                ColourBy::Speed => s.vel[i].length(),
                ColourBy::Density => s.density[i],
                ColourBy::Pressure => s.pressure[i],
            };
            let c = colour_map(((value - lo) / (hi - lo)) as f32);
            PointSprite {
                pos: [s.pos[i].x as f32, s.pos[i].y as f32, 0.0],
                size: self.point_size,
                colour: [c[0], c[1], c[2], 1.0],
            }
        }));
    }

    fn counters(&self) -> Counters {
        Counters {
            steps: self.steps,
            particles: self.solver.len() as u64,
            particle_steps: self.solver.substeps_particles,
            born: self.emitted,
            substeps: self.solver.substeps,
            neighbour_searches: self.solver.grid_builds,
            ..Default::default()
        }
    }

    fn metrics(&self) -> Vec<(&'static str, f64)> {
        let (mean, max) = self.solver.density_error();
        vec![
            ("substeps", self.last_substeps as f64),
            ("dt", self.solver.last_dt),
            ("max_speed", self.solver.max_speed()),
            ("kinetic_energy", self.solver.kinetic_energy()),
            ("density_error_mean", mean),
            ("density_error_max", max),
        ]
    }

    fn particle_fields(&self) -> Option<ParticleFields<'_>> {
        let s = &self.solver;
        Some(ParticleFields {
            pos: &s.pos,
            vel: &s.vel,
            density: &s.density,
            pressure: &s.pressure,
        })
    }
}

/// A perceptually ordered blue → cyan → yellow → white map on [0, 1] (clamped), close to the
/// "ice-fire" maps used for fluid speeds; dark ends stay visible on a dark background.
pub fn colour_map(t: f32) -> [f32; 3] {
    const STOPS: [[f32; 3]; 5] = [
        [0.10, 0.25, 0.75],
        [0.15, 0.55, 0.95],
        [0.35, 0.85, 0.90],
        [0.95, 0.90, 0.35],
        [1.00, 1.00, 0.95],
    ];
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) } * (STOPS.len() - 1) as f32;
    let k = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - k as f32;
    std::array::from_fn(|c| STOPS[k][c] + f * (STOPS[k + 1][c] - STOPS[k][c]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Scene, WallRule};
    use crate::sim::rng::SimRng;

    fn cfg(text: &str) -> scene::Sph {
        Scene::from_toml(text, "test.toml", "test")
            .unwrap()
            .sph
            .unwrap()
    }

    /// A domain so large no particle reaches a wall, no gravity, no wall particles.
    fn open_space(n: usize, seed: u64) -> Solver {
        let mut c = cfg(
            "[sph]\ndomain = [-10, -10, 10, 10]\nblocks = [[0, 0, 0.2, 0.2]]\nspacing = 0.02\ngravity = 0.0\nwalls = \"slip\"\nsound_speed = 20.0\n",
        );
        c.blocks.clear();
        let mut s = Solver::new(&c);
        let mut rng = SimRng::new(seed);
        for _ in 0..n {
            let p = DVec2::new(0.3 * rng.unit(), 0.3 * rng.unit());
            let v = DVec2::new(rng.signed(), rng.signed());
            s.add_particle(p, v);
        }
        s
    }

    #[test]
    fn the_pressure_force_between_two_particles_is_equal_and_opposite() {
        let k = kernels::Kernels::new(0.05);
        let mut rng = SimRng::new(3);
        for _ in 0..100 {
            let d = DVec2::new(0.03 * rng.signed(), 0.03 * rng.signed());
            let (ti, tj) = (rng.unit() * 1e-2, rng.unit() * 1e-2);
            let on_i = solver::pressure_pair(&k, scene::KernelSet::Wendland, d, d.length(), ti, tj);
            let on_j =
                solver::pressure_pair(&k, scene::KernelSet::Wendland, -d, d.length(), tj, ti);
            assert_eq!(on_i, -on_j);
            // Repulsive: i is pushed away from j.
            assert!(on_i.dot(d) >= 0.0);
        }
        // And in the solver: two particles, the viscosity pair too.
        let mut s = open_space(0, 1);
        s.add_particle(DVec2::new(0.0, 0.0), DVec2::ZERO);
        s.add_particle(DVec2::new(0.013, 0.021), DVec2::new(0.3, -0.1));
        s.evaluate();
        assert!(s.acc_of(0).length() > 0.0);
        assert_eq!(s.acc_of(0), -s.acc_of(1));
    }

    #[test]
    fn momentum_is_conserved_without_walls_and_gravity() {
        let mut s = open_space(300, 4);
        let p0 = s.momentum();
        let scale = s.mass * s.vel.iter().map(|v| v.length()).sum::<f64>();
        s.advance_to(0.05, 100_000).unwrap();
        let drift = (s.momentum() - p0).length() / scale;
        eprintln!("momentum drift after {} substeps: {drift:.2e}", s.substeps);
        assert!(s.substeps > 20);
        assert!(drift < 1e-12, "{drift:e}");
    }

    #[test]
    fn results_are_bit_identical_for_any_thread_count() {
        let run = |threads| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let c = Scene::load("sph-dam-break").unwrap().sph.unwrap();
            let mut c = c;
            c.spacing = 0.02;
            let mut s = Solver::new(&c);
            pool.install(|| s.advance_to(0.1, 100_000).unwrap());
            (s.pos, s.vel, s.density)
        };
        assert!(run(1) == run(2));
    }

    #[test]
    fn a_resting_tank_settles_and_is_hydrostatic() {
        // Tait with c0 = 10·√(2gH); gravity eased in over 0.5 s so the column does not ring.
        let c = cfg(
            "[sph]\ndomain = [0, 0, 0.5, 0.7]\nblocks = [[0, 0, 0.5, 0.5]]\nspacing = 0.0125\ngravity_ramp = 0.5\n",
        );
        let r = validation::hydrostatic(&c, 4.0).unwrap();
        eprintln!(
            "hydrostatic: worst band error {:.4}, interior density error max {:.4}, KE {:.2e} J/m at 0.8 s, {:.2e} at 4 s ({:.1e} of the potential energy)",
            r.pressure_error,
            r.density_error,
            r.kinetic_early,
            r.kinetic_late,
            r.kinetic_late / r.potential
        );
        // The default walls bring the fluid to rest: kinetic energy decays to near zero.
        assert!(
            r.kinetic_late < 0.2 * r.kinetic_early && r.kinetic_late < 1e-4 * r.potential,
            "{r:?}"
        );
        assert!(r.pressure_error < 0.05, "pressure vs depth off: {r:?}");
        assert!(r.density_error < 0.01, "density error: {r:?}");
    }

    #[test]
    fn the_dam_break_front_follows_martin_and_moyce() {
        let e = validation::dam_break_error(0.02);
        eprintln!(
            "dam break, {} particles: front error over T ∈ [1, 3] worst {:.3}, mean {:.3}",
            e.particles, e.worst, e.mean
        );
        assert!(e.worst < 0.10, "{e:?}");
    }

    fn falling_square(walls: WallRule) -> SphSim {
        let mut c = Scene::load("sph-falling-square").unwrap().sph.unwrap();
        c.spacing = 0.02;
        c.walls = walls;
        SphSim::new(&c)
    }

    #[test]
    fn every_wall_rule_keeps_the_falling_square_in_the_box() {
        for rule in [
            WallRule::Reflect,
            WallRule::NoSlip,
            WallRule::Slip,
            WallRule::Particles,
        ] {
            let mut sim = falling_square(rule);
            let d = sim.solver.domain;
            for _ in 0..100 {
                sim.step().unwrap();
                sim.end_frame().unwrap();
                for p in &sim.solver.pos {
                    assert!(
                        p.x >= d[0] && p.x <= d[2] && p.y >= d[1] && p.y <= d[3],
                        "{rule:?}: {p}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_emitter_adds_particles_at_its_rate_up_to_the_maximum() {
        let c = cfg(
            "[sph]\ndomain = [0, 0, 1, 1]\nspacing = 0.02\n[sph.emitter]\nposition = [0.1, 0.8]\nspeed = 1.0\nrate = 40.0\nmax_particles = 30\n",
        );
        let mut sim = SphSim::new(&c);
        for _ in 0..50 {
            sim.step().unwrap();
        }
        assert_eq!(sim.solver.len(), 20, "40/s for 0.5 s");
        for _ in 0..100 {
            sim.step().unwrap();
        }
        assert_eq!(sim.solver.len(), 30);
        assert_eq!(sim.counters().born, 30);
    }

    #[test]
    fn a_blow_up_names_the_time_and_what_to_change() {
        // Bypassing validation, as a scene built in code could: 50× the stable substep.
        let mut c = Scene::load("sph-falling-square").unwrap().sph.unwrap();
        c.spacing = 0.02;
        c.fixed_dt = Some(50.0 * c.dt_limit());
        let mut sim = SphSim::new(&c);
        let err = (0..200)
            .find_map(|_| sim.step().and_then(|_| sim.end_frame()).err())
            .expect("must blow up");
        let msg = err.to_string();
        assert!(
            msg.contains("t = ") && msg.contains("sph.cfl") && msg.contains("sph.sound_speed"),
            "{msg}"
        );
    }

    #[test]
    fn colour_map_is_clamped_and_ordered() {
        assert_eq!(colour_map(-1.0), colour_map(0.0));
        assert_eq!(colour_map(2.0), colour_map(1.0));
        assert_eq!(colour_map(f32::NAN), colour_map(0.0));
        let lum = |c: [f32; 3]| 0.3 * c[0] + 0.6 * c[1] + 0.1 * c[2];
        assert!(
            (0..10)
                .all(|k| lum(colour_map(k as f32 / 10.0)) < lum(colour_map((k + 1) as f32 / 10.0)))
        );
    }
}

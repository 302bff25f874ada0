//! SPH scenes: the thesis's 2D ones (ch. 6: the falling square, the dam break and the
//! emitter) and 3D ones, from one core generic over the dimension (`dim`). This module runs one
//! (its emitter, its steps, its counters and metrics); drawing it and its checkpoint are in
//! `draw` and `state`, the physics in the solver's modules.

pub mod boundary;
pub mod dim;
mod draw;
mod fingerprints;
pub mod fluid;
pub mod forces;
pub mod grid;
pub mod kernels;
pub mod neighbours;
pub mod par;
pub mod params;
pub mod pressure;
pub mod roofline;
pub mod solver;
mod state;
#[cfg(test)]
mod tests_3d;
pub mod validation;

use super::{Counters, Interrupt, ParticleFields, SimError, Simulation, StateError};
use crate::draw::DrawData;
use crate::scene::{self, ColourBy, Look, SolverKind};
use dim::{D2, D3, Dim};
pub use draw::colour_map;
use solver::Solver;

/// The simulation of an `[sph]` table, in the dimension of its `domain`.
pub fn build(cfg: &scene::Sph) -> Box<dyn Simulation> {
    match cfg.dims() {
        3 => Box::new(SphSim::<D3>::new(cfg)),
        _ => Box::new(SphSim::<D2>::new(cfg)),
    }
}

pub struct SphSim<D: Dim> {
    pub solver: Solver<D>,
    cfg: scene::Sph,
    steps: u64,
    emitted: u64,
    /// Emissions owed from fractional rates.
    carry: f64,
    colour_range: [f64; 2],
    point_size: f32,
    last_substeps: u32,
    interrupt: Interrupt,
    /// A 3D nozzle's particles as offsets from its centre (empty: a point nozzle, 2D).
    nozzle: Vec<D::V>,
}

/// The offsets of a 3D nozzle's disc: `disc` in the plane across `dir`.
fn nozzle<D: Dim>(e: &scene::Emitter, spacing: f64) -> Vec<D::V> {
    if D::N != 3 {
        return Vec::new();
    }
    // Two unit vectors across the direction span the nozzle's plane.
    let (u, v) = glam::DVec3::from_array(e.direction_3d()).any_orthonormal_pair();
    e.disc(spacing)
        .into_iter()
        .map(|[a, b]| D::from_xyz((u * a + v * b).to_array()))
        .collect()
}

impl<D: Dim> SphSim<D> {
    pub fn new(cfg: &scene::Sph) -> SphSim<D> {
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
            interrupt: Interrupt::default(),
            nozzle: cfg
                .emitter
                .as_ref()
                .map_or(Vec::new(), |e| nozzle::<D>(e, cfg.spacing)),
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
        // 2D: a point nozzle in the x–y plane, one particle an emission; 3D: a disc.
        let dir = if D::N == 3 {
            D::from_xyz(e.direction_3d())
        } else {
            let (s, c) = e.direction_deg.to_radians().sin_cos();
            D::from_xyz([c, s, 0.0])
        };
        let max = e.max_particles as usize;
        while self.carry >= 1.0 && self.solver.len() < max {
            self.carry -= 1.0;
            // Born where it would be by now had it left the nozzle on time, so a stream of
            // particles keeps its spacing whatever the step.
            let late = self.carry / e.rate;
            let at = std::array::from_fn(|a| e.position.get(a).copied().unwrap_or(0.0));
            let p = D::from_xyz(at) + dir * (e.speed * late);
            if self.nozzle.is_empty() {
                self.solver.add_particle(p, dir * e.speed);
                self.emitted += 1;
            }
            for &offset in &self.nozzle {
                if self.solver.len() >= max {
                    break;
                }
                self.solver.add_particle(p + offset, dir * e.speed);
                self.emitted += 1;
            }
        }
        if self.solver.len() as u64 >= e.max_particles as u64 {
            self.carry = 0.0;
        }
    }
}

impl<D: Dim> Simulation for SphSim<D> {
    fn set_interrupt(&mut self, interrupt: Interrupt) {
        self.interrupt = interrupt;
    }

    fn save_state(&self) -> Vec<u8> {
        self.state_bytes()
    }

    fn load_state(&mut self, bytes: &[u8]) -> Result<(), StateError> {
        self.restore(bytes)
    }

    fn step(&mut self) -> Result<(), SimError> {
        let t0 = self.solver.time();
        let t1 = (self.steps + 1) as f64 * self.cfg.dt;
        self.emit(t0, t1);
        self.last_substeps =
            self.solver
                .advance_interruptible(t1, self.cfg.max_substeps, &self.interrupt)?;
        self.steps += 1;
        Ok(())
    }

    fn end_frame(&mut self) -> Result<(), SimError> {
        // The frame's solver figures stay readable (metrics) until the next step starts anew.
        self.solver.close_window();
        self.solver.check()
    }

    fn time(&self) -> f64 {
        self.solver.time()
    }

    fn draw(&self, out: &mut DrawData) {
        match self.cfg.look() {
            Look::Liquid => self.draw_liquid(out),
            Look::Particles => self.draw_particles(out),
        }
    }

    fn counters(&self) -> Counters {
        Counters {
            steps: self.steps,
            particles: self.solver.len() as u64,
            particle_steps: self.solver.progress.substeps_particles,
            born: self.emitted,
            substeps: self.solver.progress.substeps,
            neighbour_searches: self.solver.progress.grid_builds,
            ..Default::default()
        }
    }

    fn metrics(&self) -> Vec<(&'static str, f64)> {
        let (mean, max) = self.solver.density_error();
        let mut m = vec![
            ("substeps", self.last_substeps as f64),
            ("dt", self.solver.progress.last_dt),
            ("max_speed", self.solver.max_speed()),
            ("kinetic_energy", self.solver.kinetic_energy()),
            ("density_error_mean", mean),
            ("density_error_max", max),
        ];
        if self.solver.solver_kind() == SolverKind::Dfsph {
            // Over the frame's steps: iterations per step, and the worst error a solve ended
            // with (mean over the particles, fraction of ρ0).
            let w = self.solver.progress.window;
            let per_step = |x: u32| x as f64 / w.steps.max(1) as f64;
            m.extend([
                ("solver_iterations_density", per_step(w.density_iterations)),
                (
                    "solver_iterations_divergence",
                    per_step(w.divergence_iterations),
                ),
                ("solver_density_error", w.density_error),
                ("solver_divergence_error", w.divergence_error),
            ]);
        }
        m
    }

    fn particle_fields(&self) -> Option<ParticleFields<'_>> {
        let f = &self.solver.fluid;
        Some(ParticleFields {
            pos: D::vectors(&f.pos),
            vel: D::vectors(&f.vel),
            density: &f.density,
            pressure: &f.pressure,
        })
    }
}

#[cfg(test)]
mod tests {
    use glam::DVec2;

    use super::*;
    use crate::scene::{Scene, WallRule};
    use crate::sim::rng::SimRng;

    fn cfg(text: &str) -> scene::Sph {
        Scene::from_toml(text, "test.toml", "test")
            .unwrap()
            .sph()
            .cloned()
            .unwrap()
    }

    const SOLVERS: [SolverKind; 2] = [SolverKind::Wcsph, SolverKind::Dfsph];

    /// A domain so large no particle reaches a wall, no gravity, no wall particles: `n`
    /// particles on a jittered lattice of 0.02 m with random velocities (they crowd and part).
    pub(super) fn open_space<D: Dim>(n: usize, seed: u64, solver: SolverKind) -> Solver<D> {
        let mut c = cfg(match D::N {
            3 => {
                "[sph]\ndomain = [-2, -2, -2, 2, 2, 2]\nblocks = [[0, 0, 0, 0.1, 0.1, 0.1]]\nspacing = 0.02\ngravity = 0.0\nwalls = \"slip\"\nsound_speed = 20.0\n"
            }
            _ => {
                "[sph]\ndomain = [-10, -10, 10, 10]\nblocks = [[0, 0, 0.2, 0.2]]\nspacing = 0.02\ngravity = 0.0\nwalls = \"slip\"\nsound_speed = 20.0\n"
            }
        });
        c.blocks.clear();
        c.solver = solver;
        let mut s = Solver::<D>::new(&c);
        let mut rng = SimRng::new(seed);
        let side = (n as f64).powf(1.0 / D::N as f64).ceil() as usize;
        for k in 0..n {
            let ijk = [k % side, (k / side) % side, k / (side * side)];
            let mut random = |a: usize| if a < D::N { rng.signed() } else { 0.0 };
            let p: [f64; 3] = std::array::from_fn(|a| 0.02 * (ijk[a] as f64 + 0.2 * random(a)));
            let v: [f64; 3] = std::array::from_fn(&mut random);
            s.add_particle(D::from_xyz(p), D::from_xyz(v));
        }
        s
    }

    #[test]
    fn the_pair_forces_between_two_particles_are_equal_and_opposite() {
        for solver in SOLVERS {
            let mut s = open_space::<D2>(0, 1, solver);
            s.add_particle(DVec2::new(0.0, 0.0), DVec2::ZERO);
            s.add_particle(DVec2::new(0.013, 0.021), DVec2::new(0.3, -0.1));
            let before = s.fluid.vel[0] + s.fluid.vel[1];
            let speeds: f64 = s.fluid.vel.iter().map(|v| v.length()).sum();
            s.step(1e-3);
            // No gravity, no walls: whatever changed the velocities was the pair's forces.
            let after = s.fluid.vel[0] + s.fluid.vel[1];
            let changed = (s.fluid.vel.iter().map(|v| v.length()).sum::<f64>() - speeds).abs();
            assert!(changed > 1e-9, "{solver:?}: no force between the pair");
            assert!(
                (after - before).length() < 1e-15,
                "{solver:?}: {after} vs {before}"
            );
        }
    }

    #[test]
    fn momentum_is_conserved_without_walls_and_gravity() {
        for solver in SOLVERS {
            let mut s = open_space::<D2>(300, 4, solver);
            let p0 = s.momentum();
            let scale = s.params.mass * s.fluid.vel.iter().map(|v| v.length()).sum::<f64>();
            s.advance_to(0.05, 100_000).unwrap();
            let drift = (s.momentum() - p0).length() / scale;
            eprintln!(
                "{solver:?}: momentum drift after {} substeps: {drift:.2e}",
                s.progress.substeps
            );
            assert!(s.progress.substeps > 5);
            assert!(drift < 1e-12, "{solver:?}: {drift:e}");
        }
    }

    /// The dam break at 6,400 particles, so the passes run in parallel with 2 threads.
    #[test]
    fn results_are_bit_identical_for_any_thread_count() {
        for solver in SOLVERS {
            let run = |threads| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                let mut c = Scene::load("sph-dam-break")
                    .unwrap()
                    .sph()
                    .cloned()
                    .unwrap();
                c.spacing = 0.005;
                c.solver = solver;
                let mut s = Solver::<D2>::new(&c);
                assert!(s.len() >= par::PARALLEL_MIN);
                pool.install(|| s.advance_to(0.05, 100_000).unwrap());
                s.fluid
            };
            assert!(run(1) == run(2), "{solver:?}");
        }
    }

    fn resting_tank(solver: SolverKind) -> scene::Sph {
        let mut c = cfg(
            "[sph]\ndomain = [0, 0, 0.5, 0.7]\nblocks = [[0, 0, 0.5, 0.5]]\nspacing = 0.0125\ngravity_ramp = 0.5\n",
        );
        c.solver = solver;
        c
    }

    #[test]
    fn a_resting_tank_settles_and_is_hydrostatic() {
        // WCSPH: Tait with c0 = 10·√(2gH); DFSPH at its default 0.05 % density tolerance.
        // Gravity eased in over 0.5 s so the column does not ring. Pressure is held against
        // the weight of the fluid above (against the depth below the top particle DFSPH reads
        // 3 % more, because its top layer settles 0.4 spacing closer together), averaged over
        // the substeps of the last second. One DFSPH step's pressure is only what its solve
        // needed for that step's compression: instantaneous snapshots scatter 10–18 % around
        // the mean, which is what the bound is on.
        for solver in [SolverKind::Dfsph, SolverKind::Wcsph] {
            let c = resting_tank(solver);
            let r = validation::hydrostatic::<D2>(&c, 4.0).unwrap();
            eprintln!(
                "{solver:?} hydrostatic: worst band error {:.4} (from the top particle {:.4}; worst snapshot {:.4}), interior density error max {:.4}, mean {:.2e}, KE {:.2e} J/m at 0.8 s, {:.2e} at 4 s ({:.1e} of the potential energy)",
                r.pressure_error,
                r.pressure_error_geometric,
                r.pressure_error_snapshot,
                r.density_error,
                r.density_error_mean,
                r.kinetic_early,
                r.kinetic_late,
                r.kinetic_late / r.potential
            );
            // At rest: with water's viscosity nothing but the small artificial viscosity damps
            // the settling, so the bound is on the energy left, not on how fast it decays.
            assert!(r.kinetic_late < 1e-5 * r.potential, "{solver:?}: {r:?}");
            assert!(
                r.pressure_error < 0.02,
                "{solver:?}: pressure vs depth off: {r:?}"
            );
            assert!(r.density_error < 0.01, "{solver:?}: density error: {r:?}");
            if solver == SolverKind::Dfsph {
                // The solve stops as soon as its predicted mean error is under the tolerance,
                // so the density the step arrives at lands just under it (measured 4.98e-4 of
                // 5e-4).
                assert!(
                    r.density_error_mean < c.density_tolerance,
                    "mean density error over the tolerance: {r:?}"
                );
            }
        }
    }

    #[test]
    fn dfsph_iterations_stay_bounded_and_reach_the_tolerance() {
        let mut c = resting_tank(SolverKind::Dfsph);
        c.gravity_ramp = 0.0;
        let mut s = Solver::<D2>::new(&c);
        let mut worst = 0;
        let mut total = 0u64;
        let mut steps = 0u64;
        for k in 1..=50 {
            s.advance_to(k as f64 * 0.02, 10_000).unwrap();
            let w = s.close_window();
            worst = worst.max(w.density_iterations / w.steps);
            total += w.density_iterations as u64;
            steps += w.steps as u64;
            // The very first steps build the column's whole pressure from zero, which Jacobi
            // carries about a support per iteration: they may end at max_iterations, short of
            // the tolerance. After that the warm start holds it.
            if k > 5 {
                assert!(
                    w.density_error <= c.density_tolerance,
                    "frame {k}: density solve ended at {:.2e}",
                    w.density_error
                );
                assert!(
                    w.divergence_error <= c.divergence_tolerance,
                    "frame {k}: {w:?}"
                );
            }
        }
        eprintln!(
            "DFSPH tank from rest, full gravity at once: {:.1} density iterations per step, worst frame {worst}",
            total as f64 / steps as f64
        );
        assert!(worst < c.max_iterations, "{worst}");
        assert!((total as f64 / steps as f64) < 20.0);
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

    fn falling_square(walls: WallRule, solver: SolverKind) -> SphSim<D2> {
        let mut c = Scene::load("sph-falling-square")
            .unwrap()
            .sph()
            .cloned()
            .unwrap();
        c.spacing = 0.02;
        c.walls = walls;
        c.solver = solver;
        SphSim::<D2>::new(&c)
    }

    #[test]
    fn every_wall_rule_keeps_the_falling_square_in_the_box() {
        for solver in SOLVERS {
            for rule in [
                WallRule::Reflect,
                WallRule::NoSlip,
                WallRule::Slip,
                WallRule::Particles,
            ] {
                let mut sim = falling_square(rule, solver);
                let d = sim.solver.domain();
                for _ in 0..100 {
                    sim.step().unwrap();
                    sim.end_frame()
                        .unwrap_or_else(|e| panic!("{solver:?} {rule:?}: {e}"));
                    for p in &sim.solver.fluid.pos {
                        assert!(d.contains::<D2>(*p), "{solver:?} {rule:?}: {p}");
                    }
                }
            }
        }
    }

    #[test]
    fn the_emitter_adds_particles_at_its_rate_up_to_the_maximum() {
        let c = cfg(
            "[sph]\ndomain = [0, 0, 1, 1]\nspacing = 0.02\n[sph.emitter]\nposition = [0.1, 0.8]\nspeed = 1.0\nrate = 40.0\nmax_particles = 30\n",
        );
        let mut sim = SphSim::<D2>::new(&c);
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
    fn too_few_substeps_is_told_apart_from_a_blow_up() {
        let mut c = Scene::load("sph-falling-square")
            .unwrap()
            .sph()
            .cloned()
            .unwrap();
        c.max_substeps = 1;
        let mut sim = SphSim::<D2>::new(&c);
        let e = (0..10).find_map(|_| sim.step().err()).unwrap();
        let SimError::TooManySubsteps { needed, max, .. } = &e else {
            panic!("{e}");
        };
        assert_eq!(*max, 1);
        assert!(*needed > 1.0, "{e}");
        let e = e.to_string();
        assert!(!e.contains("blew up") && !e.contains("sound_speed"), "{e}");
        assert!(e.contains("raise sph.max_substeps to at least"), "{e}");
    }

    #[test]
    fn a_blow_up_names_the_time_and_what_to_change() {
        // Bypassing validation, as a scene built in code could: 50× the stable substep.
        for solver in SOLVERS {
            let mut c = Scene::load("sph-falling-square")
                .unwrap()
                .sph()
                .cloned()
                .unwrap();
            c.spacing = 0.02;
            c.solver = solver;
            c.fixed_dt = Some(50.0 * c.dt_limit());
            let mut sim = SphSim::<D2>::new(&c);
            let err = (0..200)
                .find_map(|_| sim.step().and_then(|_| sim.end_frame()).err())
                .expect("must blow up");
            let msg = err.to_string();
            assert!(msg.contains("t = ") && msg.contains("sph.cfl"), "{msg}");
        }
    }

    #[test]
    fn dfsph_metrics_report_the_solves() {
        let mut c = Scene::load("sph-falling-square")
            .unwrap()
            .sph()
            .cloned()
            .unwrap();
        c.spacing = 0.02;
        c.solver = SolverKind::Dfsph;
        let mut sim = SphSim::<D2>::new(&c);
        for _ in 0..30 {
            sim.step().unwrap();
        }
        sim.end_frame().unwrap();
        let m: std::collections::HashMap<_, _> = sim.metrics().into_iter().collect();
        assert!(m["solver_iterations_density"] >= c.min_iterations as f64);
        assert!(m["solver_density_error"] <= c.density_tolerance);
        assert!(m.contains_key("solver_iterations_divergence"));
        assert!(m.contains_key("solver_divergence_error"));
    }
}

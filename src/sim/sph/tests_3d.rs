//! The core in 3D: the same solvers as the 2D scenes, checked where 3D has its own answers
//! (hydrostatics in a box, a thin slab against the 2D run at the same spacing) and for the
//! properties every run keeps (momentum, thread count, checkpoints).

use super::dim::{D2, D3};
use super::solver::Solver;
use super::validation::{self, MARTIN_MOYCE, SCORED};
use super::{SphSim, par};
use crate::scene::{self, Scene, SolverKind, SphBox, WallRule};
use crate::sim::Simulation;

fn cfg(text: &str) -> scene::Sph {
    Scene::from_toml(text, "test.toml", "test")
        .unwrap()
        .sph()
        .cloned()
        .unwrap()
}

/// A 3D column a × a × depth at the left wall of the 2D dam break's tank.
fn dam_break_3d(across: u32, depth: f64) -> scene::Sph {
    let mut c = Scene::load("sph-dam-break")
        .unwrap()
        .sph()
        .cloned()
        .unwrap();
    let a = c.blocks[0].size()[0];
    let [x0, y0, _] = c.domain.min();
    let [x1, y1, _] = c.domain.max();
    c.domain = SphBox::d3([x0, y0, 0.0, x1, y1, depth]);
    c.blocks = vec![SphBox::d3([x0, y0, 0.0, x0 + a, y0 + a, depth])];
    c.spacing = a / across as f64;
    c.look = Some(scene::Look::Particles);
    c.support = 2.0;
    c
}

#[test]
fn a_3d_resting_tank_settles_and_is_hydrostatic() {
    // 12 × 16 × 12 particles (2,304) at support 2 (33 neighbours, SPlisHSPlasH's 3D support),
    // gravity eased in over 0.5 s; pressure averaged over the substeps of the last second in
    // four depth bands at least 2h from the surface, the floor and the four side walls.
    let c = cfg(
        "[sph]\ndomain = [0, 0, 0, 0.3, 0.55, 0.3]\nblocks = [[0, 0, 0, 0.3, 0.4, 0.3]]\nspacing = 0.025\nsupport = 2.0\ngravity_ramp = 0.5\nsolver = \"dfsph\"\n",
    );
    let r = validation::hydrostatic::<D3>(&c, 3.0).unwrap();
    eprintln!("3D hydrostatic: {r:?}");
    assert_eq!(r.particles, 12 * 16 * 12);
    assert!(r.kinetic_late < 1e-4 * r.potential, "{r:?}");
    assert!(r.pressure_error < 0.03, "pressure vs depth off: {r:?}");
    assert!(r.density_error < 0.01, "density error: {r:?}");
    assert!(r.density_error_mean < c.density_tolerance, "{r:?}");
}

/// A slab of the dam break's column four spacings deep between walls without friction is the
/// 2D dam break at the same spacing (`cargo bench --bench sph -- slab` runs it finer).
#[test]
fn a_thin_3d_slab_follows_the_2d_dam_break() {
    let across = 20;
    let (flat, slab) = validation::slab_and_flat(across, 4);
    let f2 = validation::dam_break_front::<D2>(&flat).unwrap();
    let f3 = validation::dam_break_front::<D3>(&slab).unwrap();
    assert_eq!(f3.particles, 4 * f2.particles);
    let (worst_p99, _) = validation::front_error(&f3.p99, |k| f2.p99[k].1);
    let (worst_max, _) = validation::front_error(&f3.max, |k| f2.max[k].1);
    eprintln!(
        "slab against 2D over T in {SCORED:?}: x99 {worst_p99:.4}, max x {worst_max:.4}; 2D x99 {:?}, 3D x99 {:?}",
        f2.p99, f3.p99
    );
    assert_eq!(f3.p99.len(), MARTIN_MOYCE.len());
    // Measured at 20 across: x99 2.3 % and max x 2.1 % at worst (the slab a little ahead
    // late in the surge), the mean well under; the bound leaves room for nothing more.
    assert!(worst_p99 < 0.03, "x99 off the 2D front by {worst_p99}");
}

#[test]
fn momentum_is_conserved_in_3d_without_walls_and_gravity() {
    for solver in [SolverKind::Wcsph, SolverKind::Dfsph] {
        let mut s = super::tests::open_space::<D3>(343, 4, solver);
        let p0 = s.momentum();
        let scale = s.params.mass * s.fluid.vel.iter().map(|v| v.length()).sum::<f64>();
        s.advance_to(0.02, 100_000).unwrap();
        let drift = (s.momentum() - p0).length() / scale;
        eprintln!("{solver:?} 3D: momentum drift {drift:.2e}");
        assert!(drift < 1e-12, "{solver:?}: {drift}");
    }
}

#[test]
fn a_3d_run_is_bit_identical_for_any_thread_count() {
    for solver in [SolverKind::Wcsph, SolverKind::Dfsph] {
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut c = dam_break_3d(10, 0.28);
            c.solver = solver;
            let mut s = Solver::<D3>::new(&c);
            assert!(s.len() >= par::PARALLEL_MIN);
            pool.install(|| s.advance_to(0.03, 100_000).unwrap());
            s.fluid
        };
        assert!(run(1) == run(2), "{solver:?}");
    }
}

#[test]
fn a_restored_3d_state_continues_bit_for_bit() {
    let c = dam_break_3d(8, 0.1);
    let mut a = SphSim::<D3>::new(&c);
    for _ in 0..4 {
        a.step().unwrap();
    }
    let saved = a.save_state();
    let mut b = SphSim::<D3>::new(&c);
    b.load_state(&saved).unwrap();
    for _ in 0..4 {
        a.step().unwrap();
        b.step().unwrap();
    }
    assert!(a.solver.fluid == b.solver.fluid);
    assert_eq!(a.save_state(), b.save_state());
    // A 2D state is not a 3D one.
    let flat = Scene::load("sph-dam-break")
        .unwrap()
        .sph()
        .cloned()
        .unwrap();
    let two = SphSim::<D2>::new(&flat).save_state();
    assert!(b.load_state(&two).is_err());
}

/// A 3D nozzle emits its disc (radius one spacing: five particles) `rate` times a second, each
/// particle at the nozzle's speed along its direction, up to `max_particles`.
#[test]
fn a_3d_nozzle_emits_discs_at_its_rate_up_to_the_maximum() {
    let c = cfg(
        "[sph]\ndomain = [0, 0, 0, 0.4, 0.4, 0.4]\nblocks = []\nspacing = 0.02\nsupport = 2.0\nsolver = \"dfsph\"\n[sph.emitter]\nposition = [0.2, 0.3, 0.2]\ndirection = [0, -2, 0]\nspeed = 1.0\nrate = 40.0\nmax_particles = 120\n",
    );
    let mut sim = SphSim::<D3>::new(&c);
    // The first disc (at 0.025 s, the third step): the centre and four around it, leaving
    // along −y at the nozzle's speed.
    for _ in 0..3 {
        sim.step().unwrap();
    }
    assert_eq!(sim.counters().born, 5);
    for v in &sim.solver.fluid.vel {
        assert!(v.y < -0.9 && v.x.abs() < 0.1 && v.z.abs() < 0.1, "{v}");
    }
    // 0.31 s at 40 discs a second: 12 discs (12.4 owed).
    for _ in 3..31 {
        sim.step().unwrap();
    }
    assert_eq!(sim.counters().born, 60);
    for _ in 0..40 {
        sim.step().unwrap();
    }
    assert_eq!(sim.counters().born, 120, "stops at max_particles");
    assert_eq!(sim.solver.len(), 120);
    let d = sim.solver.domain();
    assert!(sim.solver.fluid.pos.iter().all(|&p| d.contains::<D3>(p)));
}

/// Every wall rule keeps a falling 3D block inside the box.
#[test]
fn every_wall_rule_keeps_a_3d_block_in_the_box() {
    for rule in [
        WallRule::Particles,
        WallRule::Slip,
        WallRule::Reflect,
        WallRule::NoSlip,
    ] {
        let mut c = cfg(
            "[sph]\ndomain = [0, 0, 0, 0.3, 0.3, 0.2]\nblocks = [[0.05, 0.1, 0.05, 0.2, 0.25, 0.15]]\nspacing = 0.025\nsupport = 2.0\nsolver = \"dfsph\"\n",
        );
        c.walls = rule;
        let mut sim = SphSim::<D3>::new(&c);
        let d = sim.solver.domain();
        for _ in 0..30 {
            sim.step().unwrap();
            sim.end_frame().unwrap_or_else(|e| panic!("{rule:?}: {e}"));
        }
        assert!(
            sim.solver.fluid.pos.iter().all(|&p| d.contains::<D3>(p)),
            "{rule:?}"
        );
    }
}
